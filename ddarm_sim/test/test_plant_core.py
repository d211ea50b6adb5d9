"""The plant core against the paper's single-link model and physical invariants."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ddarm_description.params import load_arm_params
from ddarm_sim.plant.disturbance import Disturbance
from ddarm_sim.plant.encoder import Encoders
from ddarm_sim.plant.plant import Plant, PlantConfig

PARAMS = load_arm_params()
ALL = PARAMS.joint_names


def single_joint_config(joint: str, **kw) -> PlantConfig:
    """Section 3.4: the other joints immobilised; gravity and friction neglected."""
    return PlantConfig(
        locked_joints=tuple(n for n in ALL if n != joint), gravity=False, friction=False, end_stops=False, **kw
    )


@pytest.mark.parametrize(
    "joint,theta2_deg", [("joint_1", 0.0), ("joint_1", 45.0), ("joint_1", 90.0), ("joint_4", 0.0), ("joint_6", 0.0)]
)
def test_voltage_step_matches_first_order_model(joint, theta2_deg):
    """Eqs. (11)-(12): qdot(t) = K u (1 - exp(-t/T)), T = J_ii / C, K = K*/C."""
    i = PARAMS.index(joint)
    q0 = np.zeros(6)
    q0[1] = math.radians(theta2_deg)
    plant = Plant(PARAMS, single_joint_config(joint), q0)
    j_ii = plant.dynamics.mass_matrix(q0)[i, i]
    t_model = j_ii / PARAMS.back_emf_damping[i]
    u = np.zeros(6)
    u[i] = 0.2 * PARAMS.input_limit[i]
    n = int(5 * t_model / plant.config.control_period_s)
    t = np.arange(1, n + 1) * plant.config.control_period_s
    vel = np.array([plant.step(u).true_velocity[i] for _ in range(n)])
    k_gain = PARAMS.kstar[i] / PARAMS.back_emf_damping[i]
    assert vel[-1] == pytest.approx(k_gain * u[i], rel=0.01)
    # time constant from the 63.2 % crossing, interpolated
    target = (1 - math.exp(-1)) * k_gain * u[i]
    k = int(np.searchsorted(vel, target))
    t_63 = t[k - 1] + (target - vel[k - 1]) / (vel[k] - vel[k - 1]) * (t[k] - t[k - 1])
    assert t_63 == pytest.approx(t_model, rel=0.01)


def test_energy_is_conserved_without_damping_friction_or_input():
    rng = np.random.default_rng(7)
    q0 = rng.uniform(PARAMS.lower * 0.5, PARAMS.upper * 0.5)
    v0 = rng.uniform(-1.0, 1.0, 6)
    plant = Plant(PARAMS, PlantConfig(back_emf=False, friction=False, end_stops=False), q0, v0)
    e0 = plant.energy()
    drift = 0.0
    for _ in range(10_000):  # 10 s at 1 kHz
        plant.step(np.zeros(6))
        drift = max(drift, abs(plant.energy() - e0))
    # RK4 at 1 ms over 10 s keeps the energy to 7e-10 of itself here (its error is of
    # order dt^4); 1e-8 leaves room for other platforms' floating point, not for a
    # first-order scheme or a wrong force term (drift of order 1e-3 and more)
    assert drift / abs(e0) < 1e-8


def test_energy_never_increases_with_back_emf_damping():
    rng = np.random.default_rng(8)
    plant = Plant(
        PARAMS, PlantConfig(friction=False, end_stops=False), rng.uniform(-0.5, 0.5, 6), rng.uniform(-1.0, 1.0, 6)
    )
    energy = [plant.energy()]
    for _ in range(3000):
        plant.step(np.zeros(6))
        energy.append(plant.energy())
    assert np.all(np.diff(energy) <= 1e-9 * abs(energy[0]))
    assert energy[-1] < energy[0]


def test_gravity_holding_voltage_keeps_the_arm_still():
    """u = g(q)/K* holds the arm; g from RNEA(q, 0, 0) matches dU/dq of the potential."""
    rng = np.random.default_rng(9)
    for _ in range(5):
        q0 = rng.uniform(PARAMS.lower * 0.8, PARAMS.upper * 0.8)
        plant = Plant(PARAMS, PlantConfig(friction=False), q0)
        g = plant.dynamics.inverse(q0, np.zeros(6), np.zeros(6))
        eps = 1e-6
        grad = np.array(
            [
                (plant.dynamics.potential_energy(q0 + eps * e) - plant.dynamics.potential_energy(q0 - eps * e))
                / (2 * eps)
                for e in np.eye(6)
            ]
        )
        np.testing.assert_allclose(g, grad, atol=1e-5)
        if np.any(np.abs(g) > PARAMS.peak_torque):
            continue
        for _ in range(200):
            m = plant.step(g / PARAMS.kstar)
        assert np.abs(m.true_position - q0).max() < 1e-9
        np.testing.assert_allclose(m.torque, g, atol=1e-9)


def test_encoder_position_steps_are_one_count():
    enc = Encoders(PARAMS.encoder_step, PARAMS.velocity_quantum, PARAMS.velocity_full_scale)
    q = np.linspace(-0.01, 0.01, 6001)
    for i, bits in enumerate([16, 16, 16, 16, 15, 15]):
        readings = np.unique(enc.position(np.full((6, q.size), q).T)[:, i])
        steps = np.diff(readings)
        assert steps == pytest.approx(2 * math.pi / 2**bits, rel=1e-9)
    assert np.all(enc.position(np.zeros(6)) == 0.0)


def test_velocity_reading_is_quantized_with_dead_band_and_saturation():
    enc = Encoders(PARAMS.encoder_step, PARAMS.velocity_quantum, PARAMS.velocity_full_scale)
    quantum = PARAMS.velocity_quantum
    v = np.linspace(-12.0, 12.0, 20001)
    readings = np.array([enc.velocity(np.full(6, x)) for x in v])
    for i in range(6):
        levels = readings[:, i] / quantum[i]
        np.testing.assert_allclose(levels, np.round(levels), atol=1e-9)  # multiples of 1/128 FS
        assert np.abs(readings[:, i]).max() == pytest.approx(PARAMS.velocity_full_scale[i])
    assert np.all(enc.velocity(0.99 * quantum) == 0.0)  # below 2 / 4 deg/s
    assert np.all(enc.velocity(-0.99 * quantum) == 0.0)
    np.testing.assert_allclose(enc.velocity(1.01 * quantum), quantum)
    assert math.degrees(quantum[0]) == pytest.approx(2.0) and math.degrees(quantum[5]) == pytest.approx(4.0)


def test_encoder_noise_needs_and_uses_a_seeded_generator():
    with pytest.raises(ValueError):
        Encoders(
            PARAMS.encoder_step, PARAMS.velocity_quantum, PARAMS.velocity_full_scale, velocity_noise_sd=np.full(6, 0.01)
        )
    a = [
        Encoders(
            PARAMS.encoder_step,
            PARAMS.velocity_quantum,
            PARAMS.velocity_full_scale,
            velocity_noise_sd=np.full(6, 0.05),
            rng=np.random.default_rng(3),
        ).velocity(np.full(6, 0.3))
        for _ in range(2)
    ]
    np.testing.assert_array_equal(a[0], a[1])


def test_joint_driven_into_its_stop_stops_there_and_is_reported():
    plant = Plant(PARAMS, PlantConfig(gravity=False))
    u = np.zeros(6)
    u[3] = PARAMS.input_limit[3]  # full input on joint 4
    hit = False
    for _ in range(3000):
        m = plant.step(u)
        hit |= bool(m.at_limit[3])
        assert np.all(np.isfinite(m.true_position)) and np.all(np.isfinite(m.true_velocity))
    assert hit and m.at_limit[3]
    overshoot = m.true_position[3] - PARAMS.upper[3]
    assert 0.0 < overshoot < math.radians(2.0)
    assert abs(m.true_velocity[3]) < 1e-3


def test_coulomb_friction_sticks_without_chatter():
    """Below the Coulomb level a joint does not move; a moving joint stops and stays."""
    plant = Plant(
        PARAMS, PlantConfig(gravity=False, locked_joints=("joint_1", "joint_2", "joint_3", "joint_5", "joint_6"))
    )
    fc = PARAMS.coulomb_friction[3]
    u = np.zeros(6)
    u[3] = 0.9 * fc / PARAMS.kstar[3]
    for _ in range(500):
        m = plant.step(u)
    assert m.true_velocity[3] == 0.0 and m.true_position[3] == 0.0
    plant = Plant(PARAMS, PlantConfig(gravity=False, back_emf=False), v0=np.array([0, 0, 0, 0.5, 0, 0]))
    signs = []
    for _ in range(5000):
        signs.append(np.sign(plant.step(np.zeros(6)).true_velocity[3]))
    assert signs[-1] == 0.0
    assert np.count_nonzero(np.diff(signs)) <= 2  # one stop, no sign flipping


def test_disturbance_force_at_link_tip_gives_jacobian_torque():
    plant = Plant(PARAMS, PlantConfig(gravity=False, friction=False))
    dist = Disturbance(frame="dh_frame_6", point_m=(0.0, 0.0, 0.1), force_n=(10.0, 0.0, 0.0))
    tau = dist.joint_torques(plant.dynamics, np.zeros(6))
    eps = 1e-7
    p0 = plant.dynamics.frame_position("dh_frame_6", np.zeros(6))
    assert tau.shape == (6,)
    # virtual work: tau_i = F . dp/dq_i (finite differences of the point position)
    from ddarm_description.kinematics import dh_frames

    def point(q):
        f = dh_frames(PARAMS, q)[6]
        return f[:3, 3] + f[:3, :3] @ np.array([0.0, 0.0, 0.1])

    fd = np.array([(point(eps * e) - point(-eps * e)) / (2 * eps) for e in np.eye(6)]) @ np.array([10.0, 0, 0])
    np.testing.assert_allclose(tau, fd, atol=1e-6)
    assert np.all(np.isfinite(p0))


def test_same_inputs_give_the_same_bits():
    runs = []
    for _ in range(2):
        plant = Plant(PARAMS, PlantConfig(seed=5, torque_noise_sd_nm=(0.1,) * 6))
        rng = np.random.default_rng(11)
        runs.append(np.array([plant.step(rng.uniform(-1, 1, 6)).position for _ in range(300)]))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_bad_command_is_refused_and_not_applied():
    plant = Plant(PARAMS)
    with pytest.raises(ValueError):
        plant.step(np.array([np.nan, 0, 0, 0, 0, 0]))
    with pytest.raises(ValueError):
        plant.step(np.zeros(5))
    assert plant.state.tick == 0


def test_faulted_joint_gets_zero_input():
    plant = Plant(PARAMS, PlantConfig(gravity=False, friction=False))
    m = plant.step(np.full(6, 1.0), faulted=np.array([False, False, False, True, False, False]))
    assert m.voltage[3] == 0.0 and m.faulted[3] and m.voltage[0] == 1.0


def test_one_arm_object_per_configuration_and_process(monkeypatch):
    """The plant, the gain design, the feedforward and the computed-torque law of one
    configuration share one Arm: its model is built once, each user has its own data,
    and a plant without gravity changes a copy, not the shared model."""
    import ddarm_description.model as model
    from ddarm_control.controllers.computed_torque import ComputedTorque
    from ddarm_control.feedforward import Feedforward
    from ddarm_control.gains import design_gains
    from ddarm_description.indirect_drive import load_arm, select_arm

    built = []
    original = model.build_model
    monkeypatch.setattr(model, "build_model", lambda *a, **k: built.append(k) or original(*a, **k))
    model._arm.cache_clear()
    q = np.radians([0.0, 45.0, 0.0, 0.0, 0.0, 0.0])
    arm = load_arm("direct_drive")
    plant = Plant(arm, PlantConfig(), q)
    no_gravity = Plant(PARAMS, PlantConfig(gravity=False), q)
    feedforward = Feedforward(PARAMS, "full")
    design_gains(PARAMS, q)
    ComputedTorque(PARAMS, ALL, 1e-3, q)
    assert len(built) == 1
    assert plant.dynamics.model is feedforward.model is arm.model
    assert plant.dynamics.data is not feedforward.data
    assert no_gravity.dynamics.model is not arm.model
    assert np.array_equal(arm.model.gravity.linear, [0.0, 0.0, -PARAMS.gravity_m_s2])
    assert not np.any(no_gravity.dynamics.gravity(q))
    # another configuration is another Arm (and model): the payload, the geared arm
    assert Plant(arm, PlantConfig(payload_kg=2.0), q).dynamics.arm is arm.with_payload(2.0) is not arm
    assert load_arm("indirect_drive") is model.Arm.of(select_arm("indirect_drive", PARAMS))
    assert len(built) == 3
    # Table 4's inertias are the mass matrix's diagonal at Table 4's configuration
    assert np.array_equal(arm.table_4_inertias, np.diag(plant.dynamics.mass_matrix(q)))
