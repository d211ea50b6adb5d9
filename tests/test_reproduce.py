"""The paper's numbers, CI-sized: step responses through the graph, identification and
stiffness in-process (Fig. 12's four cases are in ddarm_sim/test/test_closed_loop.py,
in-process: a launched run gives simulate's bits, tests/test_graph_features.py and
test_windows.py). Each tolerance is written beside the paper's value; where DDArm
differs from the paper by design the test says why."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ddarm_description.params import load_arm_params
from ddarm_sim.analysis.metrics import step_metrics
from ddarm_sim.experiments.identification import fit_first_order, measure_response
from ddarm_sim.experiments.rows import run_graph
from ddarm_sim.experiments.stiffness import measure_stiffness

PARAMS = load_arm_params()


@pytest.mark.ros
@pytest.mark.parametrize(
    "joint,paper_ms,tolerance",
    [
        (4, 57.0, 0.10),  # 5.2: 57 ms; DDArm within 10 %
        (6, 60.0, 0.10),  # conclusion: "less than 60 ms" (5.2's 82 ms disagrees): within 60 ms + 10 %
    ],
)
def test_step_delay_time_through_the_graph(tmp_path, joint, paper_ms, tolerance):
    tape = run_graph(f"step_joint_{joint}", tmp_path, report=False)
    m = step_metrics(tape, joint - 1, start_s=0.05)
    if joint == 4:
        assert m.delay_time_s * 1e3 == pytest.approx(paper_ms, rel=tolerance)
    else:
        assert m.delay_time_s * 1e3 <= paper_ms * (1 + tolerance)
    assert m.overshoot_fraction < 0.02  # damping factor 0.95: no overshoot to speak of


def test_identification_recovers_t_and_k_to_2_percent():
    """Synthetic data, encoder quantization on: joint 6 held alone, T = J/C, K = K*/C."""
    q = np.zeros(6)
    fr = measure_response(PARAMS, 5, q, np.geomspace(0.3, 15.0, 5), 0.3 * PARAMS.input_limit[5])
    fit = fit_first_order(fr)
    from ddarm_control.gains import inertia_at

    t_true = inertia_at(PARAMS, q)[5] / PARAMS.back_emf_damping[5]
    k_true = PARAMS.kstar[5] / PARAMS.back_emf_damping[5]
    assert fit.time_constant_s == pytest.approx(t_true, rel=0.02)
    assert fit.gain == pytest.approx(k_true, rel=0.02)


def test_one_velocity_gain_gives_a_time_constant_that_follows_the_configuration():
    """Fig. 4 / 3.4 with the paper's one circuit: joint 1's Kv designed at Table 4's
    theta_2 = 45 deg and held; under feedback T = J_11 / C' with C' fixed, so the fitted T
    at theta_2 = 0 and 90 deg scale as the model's J_11 (5.0 and 26.5 kg m^2, Table 2),
    which a re-design per configuration would hide."""
    from ddarm_control.gains import design_gains, inertia_at

    kv = design_gains(PARAMS, np.radians([0, 45, 0, 0, 0, 0]))[0].kv_v_s_per_rad
    taus, inertias = [], []
    for t2 in (0.0, 90.0):
        q = np.radians([0, t2, 0, 0, 0, 0])
        fr = measure_response(
            PARAMS, 0, q, np.geomspace(0.5, 8.0, 4), 0.3 * PARAMS.input_limit[0], kv=kv, quantized=False, cycles=3
        )
        taus.append(fit_first_order(fr).time_constant_s)
        inertias.append(inertia_at(PARAMS, q)[0])
    assert taus[1] / taus[0] == pytest.approx(inertias[1] / inertias[0], rel=0.05)
    assert inertias[1] / inertias[0] > 4.0


@pytest.mark.parametrize("joint,length", [("joint_1", 0.510), ("joint_4", 0.315), ("joint_6", 0.110)])
def test_stiffness_ratio_with_compensation_is_10(joint, length):
    """Table 5: Ks with / without the lag compensator = 10 +- 1 (7.2), on the plant as
    built (velocity quantization on) with the compensator of Fig. 14."""
    q = np.radians([0.0, 45.0, 0.0, 0.0, 0.0, 0.0])
    plain = measure_stiffness(PARAMS, joint, length, q, compensated=False)
    comp = measure_stiffness(PARAMS, joint, length, q, compensated=True)
    assert comp.ks_n_per_mm / plain.ks_n_per_mm == pytest.approx(10.0, abs=1.0)
    assert plain.ks_n_per_mm == pytest.approx(plain.ks_eq21_n_per_mm, rel=0.1)  # eq. (21)


def test_compensated_joint_1_settles_inside_the_velocity_dead_band():
    """With the zero a decade below the crossover the deflection under the lag stays put
    after it has settled (velocity quantization on): no creep."""
    from ddarm_sim.experiments.stiffness import settle_time_s

    q = np.radians([0.0, 45.0, 0.0, 0.0, 0.0, 0.0])
    designed = settle_time_s(PARAMS, "joint_1", q, compensated=True)  # 27 s: 8 time constants
    later = measure_stiffness(PARAMS, "joint_1", 0.510, q, compensated=True, settle_s=60.0)
    assert 20.0 < designed < 40.0, designed
    assert later.deflection_rad == pytest.approx(later.deflection_at(designed), rel=0.01)


@pytest.mark.parametrize("joint", ["joint_1", "joint_4", "joint_6"])
def test_the_designed_lag_is_stable_with_the_velocity_loop_open(joint):
    """Routh on J s^3 + (C + J w_p) s^2 + (C w_p + Kp*) s + Kp* w_z (inside the velocity
    dead band only C damps), checked against the roots; with the zero at omega_n / 3
    (too close to the crossover) joints 1 and 4 are not stable."""
    from ddarm_control.controller import ControllerSpec, JointControl, servo_config
    from ddarm_control.gains import inertia_at
    from ddarm_control.lag_compensator import LagCompensator, compensated_loop, stable_in_dead_band

    q = np.radians([0.0, 45.0, 0.0, 0.0, 0.0, 0.0])
    cfg = servo_config(PARAMS, ControllerSpec(joints={joint: JointControl(lag_compensator=True)}), joint, q)
    inertia = float(inertia_at(PARAMS, q)[PARAMS.index(joint)])
    c = cfg.back_emf_damping
    assert stable_in_dead_band(inertia, c, cfg.kp_star, cfg.lag)
    assert (np.roots(compensated_loop(inertia, c, cfg.kp_star, cfg.lag)).real < 0).all()
    close = LagCompensator(math.sqrt(cfg.kp_star / inertia) / 3.0)
    unstable = (np.roots(compensated_loop(inertia, c, cfg.kp_star, close)).real > 0).any()
    assert stable_in_dead_band(inertia, c, cfg.kp_star, close) == (not unstable)
    assert unstable == (joint in ("joint_1", "joint_4"))


def test_slow_speed_vibration_grows_past_the_quantization_limit():
    """Fig. 8: past Kv_max = J/(K* dt) the speed swings by more than one quantum."""
    from ddarm_sim.experiments.slow_speed import kv_limit, ramp_run, ripple_deg_s

    limit = kv_limit(PARAMS)
    quantum = math.degrees(PARAMS.velocity_quantum[5])
    assert ripple_deg_s(ramp_run(PARAMS, 0.5 * limit)) < quantum
    assert ripple_deg_s(ramp_run(PARAMS, 1.5 * limit)) > quantum


def test_repeatability_statistics_are_seeded():
    """Fig. 14: the same seed gives the same histogram, in one process or two."""
    from ddarm_sim.experiments.repeatability import run_trials

    a = run_trials(PARAMS, "joint_6", False, 4, seed=7)
    b = run_trials(PARAMS, "joint_6", False, 4, seed=7, workers=2)
    np.testing.assert_array_equal(a.errors_deg, b.errors_deg)
    assert a.sd_deg > 0.0  # the noise sources do spread it
    # without the lag compensator each trial stops inside Coulomb friction's dead band
    # f_c / (K* Kp) (0.29 deg for joint 6), read by the encoder to within one step
    from ddarm_control.gains import design_gains
    from ddarm_sim.experiments.repeatability import Q0_DEG

    kp = design_gains(PARAMS, np.radians(Q0_DEG))[5].kp_v_per_rad
    band = math.degrees(PARAMS.coulomb_friction[5] / (PARAMS.kstar[5] * kp))
    assert np.all(np.abs(a.errors_deg) <= band + math.degrees(PARAMS.encoder_step[5])), a.errors_deg


def test_fig_14_repeatability_regression_values():
    """Regression values, not the paper's: the first 20 of ``ddarm reproduce --all``'s
    seeded trials of joint 6 without the lag compensator (seeds 1983..2002), from
    ``run_trials(load_arm_params(), "joint_6", False, 20)`` on the current model; a change
    that moves their mean or SD by more than 2 % is seen here (all 200 trials:
    experiments/README.md, -0.2147 / 0.008094 deg)."""
    from ddarm_sim.experiments.repeatability import run_trials

    r = run_trials(PARAMS, "joint_6", False, 20)
    assert r.mean_deg == pytest.approx(-0.21834, rel=0.02)
    assert r.sd_deg == pytest.approx(0.0085293, rel=0.02)


def test_open_loop_phase_is_the_continuous_model_plus_half_a_period_of_hold():
    """Fig. 4's 'no phase curve passes -180 deg': the model J s^2 + C s never does
    (-90 - atan(w J/C)); the sampled plant adds the zero-order hold's w dt / 2, which is
    what takes joint 1 past -180 deg at 20 Hz (reproduce's 'Figs. 4-6 phase' row)."""
    from ddarm_control.gains import inertia_at
    from ddarm_sim.experiments.identification import measure_response
    from ddarm_sim.plant.config import PlantConfig

    q = np.radians([0.0, 45.0, 0.0, 0.0, 0.0, 0.0])
    f = 20.0
    fr = measure_response(PARAMS, 0, q, np.array([f]), 0.3 * PARAMS.input_limit[0], quantized=False)
    w = 2 * math.pi * f
    t_open = float(inertia_at(PARAMS, q)[0]) / PARAMS.back_emf_damping[0]
    continuous = -90.0 - math.degrees(math.atan(w * t_open))
    hold = math.degrees(w * PlantConfig().control_period_s / 2)
    measured = math.degrees(np.angle(fr.response[0]))
    measured = measured - 360.0 if measured > 0 else measured  # unwrapped: below -90 deg
    assert continuous > -180.0
    # within 1 deg: the fit's linear drift term leaves ~0.5 deg of the start transient
    # (the velocity settles with T = 0.9 s, slower than the 0.2 s fitted)
    assert measured == pytest.approx(continuous - hold, abs=1.0)
    assert measured < -180.0
