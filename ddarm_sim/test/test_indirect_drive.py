"""Section 4 (eqs. 13-17): the geared comparison arm and what the paper says of it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ddarm_control.gains import design_gains
from ddarm_description.indirect_drive import direct_drive_arm, indirect_drive_arm, link_inertia, select_arm
from ddarm_description.params import load_arm_params
from ddarm_sim.experiments.indirect_drive import damping_comparison, inertia_variation, step_at
from ddarm_sim.plant.plant import Plant, PlantConfig

ARM = load_arm_params()
GEARED = indirect_drive_arm(ARM)
R = ARM.indirect_drive.gear_ratio
Q_TYP = np.radians(ARM.indirect_drive.typical_configuration_deg)


def test_eq_13_to_15_torque_gain_r_and_damping_r_squared():
    np.testing.assert_allclose(GEARED.kstar, R * ARM.kstar, rtol=1e-12)
    np.testing.assert_allclose(GEARED.back_emf_damping, R**2 * ARM.back_emf_damping, rtol=1e-12)
    np.testing.assert_allclose(GEARED.peak_torque, R * ARM.peak_torque, rtol=1e-12)
    np.testing.assert_allclose(GEARED.input_limit, ARM.input_limit, rtol=1e-12)  # same amplifiers


def test_eq_17_transmission_inertia_matches_the_typical_link_inertia():
    """r^2 J_T = J_L(theta_typical): half the joint-side inertia there is the gears'."""
    j_l = link_inertia(ARM, Q_TYP)
    np.testing.assert_allclose(GEARED.reflected_inertia, j_l, rtol=1e-12)
    from ddarm_control.gains import inertia_at

    np.testing.assert_allclose(inertia_at(GEARED, Q_TYP), 2.0 * j_l, rtol=1e-9)


def test_the_direct_arm_is_the_data_files_and_geared_twice_is_geared_once():
    assert select_arm("direct_drive", ARM) is ARM
    np.testing.assert_array_equal(direct_drive_arm(GEARED).kstar, ARM.kstar)
    np.testing.assert_array_equal(indirect_drive_arm(GEARED).reflected_inertia, GEARED.reflected_inertia)
    with pytest.raises(ValueError, match="unknown arm"):
        select_arm("belt_drive", ARM)


def test_geared_plant_follows_eq_15_open_loop():
    """Voltage step on joint 6 alone (others locked, no gravity/friction): the speed
    settles at r K* u / (r^2 C) = K u / r with the time constant (J_L + r^2 J_T) / (r^2 C)."""
    cfg = PlantConfig(
        gravity=False, friction=False, locked_joints=("joint_1", "joint_2", "joint_3", "joint_4", "joint_5")
    )
    plant = Plant(GEARED, cfg, Q_TYP)
    u = np.array([0, 0, 0, 0, 0, 0.05])
    speeds = [plant.step(u).true_velocity[5] for _ in range(200)]
    j = link_inertia(ARM, Q_TYP)[5] + GEARED.reflected_inertia[5]
    t_const = j / GEARED.back_emf_damping[5]
    final = GEARED.kstar[5] * 0.05 / GEARED.back_emf_damping[5]
    assert speeds[-1] == pytest.approx(final, rel=1e-3)
    k = int(round(t_const / 1e-3))
    assert speeds[k - 1] == pytest.approx(final * (1 - math.exp(-k * 1e-3 / t_const)), rel=0.02)


def test_same_control_design_drops_velocity_feedback_where_gears_damp_enough():
    direct = design_gains(ARM, Q_TYP)
    geared = design_gains(GEARED, Q_TYP)
    for i in (0, 3, 5):  # Table 4's joints: r^2 C alone beats tau
        assert direct[i].kv_v_s_per_rad > 0 and geared[i].kv_v_s_per_rad == 0.0
        assert geared[i].damping_factor == direct[i].damping_factor


def test_damping_and_inertia_claims_of_section_4():
    for c in damping_comparison(ARM):
        assert c.damping_geared / c.damping_direct == pytest.approx(R**2)
        assert c.time_constant_geared_s < c.time_constant_direct_s / 10
    j_direct, j_geared = inertia_variation(ARM, np.array([0.0, 45.0, 90.0]))
    assert j_geared.max() / j_geared.min() < 0.5 * j_direct.max() / j_direct.min()


def test_geared_step_changes_less_with_configuration_and_stops_in_the_friction_dead_band():
    delays = {
        arm: [step_at(ARM, arm, th, duration_s=1.2)[0].delay_time_s for th in (0.0, 90.0)]
        for arm in ("direct_drive", "indirect_drive")
    }
    spread = {arm: abs(d[1] - d[0]) / min(d) for arm, d in delays.items()}
    assert spread["indirect_drive"] < 0.5 * spread["direct_drive"]
    m, t, y = step_at(ARM, "indirect_drive", 45.0, duration_s=1.2)
    error = abs(y[-1] - 1.0) * math.radians(10.0)
    gains = design_gains(GEARED, Q_TYP)[0]
    band = GEARED.coulomb_friction[0] / (GEARED.kstar[0] * gains.kp_v_per_rad)  # |e| < f_T / (K* Kp)
    assert error <= band * 1.05
