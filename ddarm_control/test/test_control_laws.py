"""Each control law against hand-computed values (sections 5-7)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from ddarm_control.controller import ControllerSpec, JointControl, servo_config
from ddarm_control.feedforward import Feedforward
from ddarm_control.gains import (
    chatters,
    closed_loop_poles,
    design_gains,
    inertia_at,
    position_gain,
    quantization_kv_limit,
    velocity_gain,
)
from ddarm_control.lag_compensator import LagCompensator
from ddarm_control.servo import ServoLaw, ServoState
from ddarm_control.speed_limit import design_speed_limit, no_brake
from ddarm_control.trajectories.reference import PointToPoint, Reference, Sinusoid, Step
from ddarm_control.trajectories.validation import check_reference, validate_points
from ddarm_control.trajectories.waypoints import interpolate_waypoints
from ddarm_description.model import build_model
from ddarm_description.params import load_arm_params

PARAMS = load_arm_params()
Q_TABLE4 = np.radians([0.0, PARAMS.identification.table_4_theta_2_deg, 0, 0, 0, 0])


def test_servo_law_matches_hand_computation():
    cfg = servo_config(
        PARAMS,
        ControllerSpec(joints={"joint_4": JointControl(kp_v_per_rad=20.0, kv_v_s_per_rad=3.0, brake=False)}),
        "joint_4",
        Q_TABLE4,
    )
    servo = ServoLaw(cfg)
    _, out = servo.step(ServoState(), 0.10, 0.08, 0.5, 0.25, 1e-3)
    assert out.voltage == pytest.approx(20.0 * 0.02 - 3.0 * 0.5 + 0.25)
    # eq. (19)-(20): u_ff = (tau_r + Kv* qdot_r) / K*, Kv* = C + K* Kv
    assert cfg.kv_star == pytest.approx(PARAMS.back_emf_damping[3] + PARAMS.kstar[3] * 3.0)
    assert servo.feedforward_voltage(1.0, 2.0, True) == pytest.approx((1.0 + cfg.kv_star * 2.0) / PARAMS.kstar[3])
    assert servo.feedforward_voltage(1.0, 2.0, False) == pytest.approx(1.0 / PARAMS.kstar[3])


def test_gain_design_reproduces_table_4_time_constants_on_the_single_link_model():
    gains = design_gains(PARAMS, Q_TABLE4)
    for joint, tau_paper in zip(PARAMS.identification.joints, PARAMS.identification.feedback_time_constant_s):
        i = PARAMS.index(joint)
        g = gains[i]
        c_eff = PARAMS.back_emf_damping[i] + PARAMS.kstar[i] * g.kv_v_s_per_rad
        assert g.inertia_kg_m2 / c_eff == pytest.approx(tau_paper, rel=0.02)


def test_position_gain_gives_the_requested_damping_factor():
    for i, g in enumerate(design_gains(PARAMS, Q_TABLE4, zeta=0.95)):
        poles = closed_loop_poles(
            g.inertia_kg_m2, PARAMS.back_emf_damping[i], PARAMS.kstar[i], g.kp_v_per_rad, g.kv_v_s_per_rad
        )
        wn = math.sqrt(np.prod(np.abs(poles)))
        zeta = -np.real(poles).sum() / (2 * wn)
        assert zeta == pytest.approx(0.95, rel=1e-6)
    assert position_gain(2.0, 4.0, 1.0, 1.0) == pytest.approx(16.0 / 8.0)
    assert velocity_gain(2.0, 0.5, 1.0, 2.0) == pytest.approx((4.0 - 1.0) / 2.0)


def test_quantization_limit_on_kv():
    j = inertia_at(PARAMS, Q_TABLE4)[5]
    limit = quantization_kv_limit(j, PARAMS.kstar[5], 1e-3)
    assert limit == pytest.approx(j / (PARAMS.kstar[5] * 1e-3))
    assert chatters(1.01 * limit, j, PARAMS.kstar[5], 1e-3)
    assert not chatters(0.99 * limit, j, PARAMS.kstar[5], 1e-3)


def fig7_brake():
    """Kv 2, limit 3 rad/s, |u| 5 V, position signal 20 V, knee at the limit, full brake at
    1.01 of it, 3 periods of look-ahead, a 0.02 rad/s quantum."""
    return design_speed_limit(
        kv=2.0,
        speed_limit=3.0,
        u_max=5.0,
        u_pos_max=20.0,
        knee_fraction=1.0,
        full_fraction=1.01,
        lookahead_periods=3.0,
        quantum=0.02,
    )


def test_brake_is_fig_7_s_curve_at_a_steady_speed_and_cancels_the_largest_position_signal():
    """Knee at the limit (3 rad/s), full brake at 1.01 of it: f(v_full) = u_pos_max + u_max
    = 25 V; below the knee the plain Kv v; symmetric in v."""
    brake = fig7_brake()
    assert brake.feedback(3.03, 3.03) == (pytest.approx(25.0), True)
    assert brake.feedback(-3.03, -3.03) == (pytest.approx(-25.0), True)
    assert brake.feedback(3.0, 3.0) == (6.0, False)  # at the limit: not braked
    assert brake.feedback(0.5) == (1.0, False)
    # Fig. 7: straight lines of slope Kv, then F Kv, meeting at the knee
    v1, v2 = 3.01, 3.02
    slope = (brake.feedback(v2, v2)[0] - brake.feedback(v1, v1)[0]) / (v2 - v1)
    assert slope == pytest.approx(brake.brake_factor * 2.0)
    assert no_brake(2.0).feedback(100.0, 0.0) == (200.0, False)
    with pytest.raises(ValueError, match="beyond the knee"):
        design_speed_limit(2.0, 3.0, 5.0, 20.0, knee_fraction=1.0, full_fraction=1.0, lookahead_periods=0.0)


def test_the_brake_looks_ahead_by_the_reading_s_last_change_beyond_one_quantum():
    """h = 3 periods, quantum 0.02 rad/s: 2.9 rad/s after a change of 0.06 may be
    2.9 + 3 (0.06 - 0.02) = 3.02 before the command acts (braked, rising or falling);
    after a change of one quantum (the quantizer alone) or none, 2.9 is 2.9 (not braked)."""
    brake = fig7_brake()
    extra = 2.0 * (brake.brake_factor - 1.0) * 0.02
    for v_prev in (2.84, 2.96):
        u, braked = brake.feedback(2.9, v_prev)
        assert braked and u == pytest.approx(2.0 * 2.9 + extra)
    assert brake.feedback(-2.9, -2.84) == (pytest.approx(-2.0 * 2.9 - extra), True)
    for v_prev in (2.9, 2.88, 2.92):
        assert brake.feedback(2.9, v_prev) == (pytest.approx(5.8), False)
    assert brake.feedback(2.99, 2.97) == (pytest.approx(5.98), False)  # at the limit, steady


def test_lag_compensator_dc_gain_ratio_is_10_and_crossover_is_untouched():
    lag = LagCompensator(zero_rad_s=1.0, ratio=10.0)
    assert lag.dc_gain() == pytest.approx(10.0)
    x, e = 0.0, 1.0
    for _ in range(200_000):  # 200 s: far past the 10 s pole
        x = lag.next_state(x, e, 1e-3)
    assert lag.output(x, e) == pytest.approx(10.0, rel=1e-6)
    w = 10.0 * lag.zero_rad_s  # a decade above the zero
    g = abs((1j * w + lag.zero_rad_s) / (1j * w + lag.pole_rad_s))
    assert g == pytest.approx(1.0, abs=0.01)


def test_lag_state_is_frozen_while_saturated_in_the_pushing_direction():
    cfg = servo_config(
        PARAMS, ControllerSpec(joints={"joint_6": JointControl(lag_compensator=True)}), "joint_6", Q_TABLE4
    )
    servo = ServoLaw(cfg)
    state, out = servo.step(ServoState(), 1.0, 0.0, 0.0, 0.0, 1e-3)  # huge error: saturated
    assert out.saturated and state.lag_state == 0.0
    state, out = servo.step(ServoState(), 1e-4, 0.0, 0.0, 0.0, 1e-3)
    assert not out.saturated and state.lag_state > 0.0


def test_feedforward_full_equals_rnea_plus_friction_of_the_plant_model():
    ff = Feedforward(PARAMS, "full")
    model = build_model(PARAMS)
    data = model.createData()
    rng = np.random.default_rng(3)
    for _ in range(10):
        q, v, a = rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6), rng.uniform(-2, 2, 6)
        expected = pin.rnea(model, data, q, v, a) + PARAMS.coulomb_friction * np.sign(v) + PARAMS.viscous_friction * v
        np.testing.assert_allclose(ff.torque(q, v, a), expected, atol=1e-12)
    q = rng.uniform(-1, 1, 6)
    np.testing.assert_allclose(
        Feedforward(PARAMS, "gravity").torque(q, np.ones(6), np.ones(6)), pin.computeGeneralizedGravity(model, data, q)
    )
    assert not Feedforward(PARAMS, "gravity").add_velocity_term
    assert Feedforward(PARAMS, "gravity+damping+coulomb").add_velocity_term
    assert np.all(Feedforward(PARAMS, "none").torque(q, q, q) == 0)
    heavy = Feedforward(PARAMS, "gravity", payload_kg=6.0).torque(q, q, q)
    assert not np.allclose(heavy, Feedforward(PARAMS, "gravity").torque(q, q, q))


def test_trajectory_samples_are_consistent():
    ref = Reference(
        (0.1,) * 6, (Sinusoid(3, 0.4, 1.5, 0.2), PointToPoint.fastest(5, 1.0, 0.1, 6.0, 50.0), Step(0, 0.05, 0.2))
    )
    s = ref.sample(2001, 1e-3)
    dt = 1e-3
    for j in (3, 5):
        np.testing.assert_allclose(np.gradient(s.position[:, j], dt)[5:-5], s.velocity[5:-5, j], atol=2e-3)
        np.testing.assert_allclose(
            np.gradient(s.velocity[:, j], dt)[5:-5], s.acceleration[5:-5, j], atol=0.5
        )  # 1 % of peak
    assert np.abs(s.velocity[:, 5]).max() <= 6.0 + 1e-9
    assert np.abs(s.acceleration[:, 5]).max() <= 50.0 + 1e-6
    assert s.position[150, 0] == pytest.approx(0.1) and s.position[250, 0] == pytest.approx(0.15)
    assert s.index(-5) == 0 and s.index(10**6) == s.num_samples - 1


def test_waypoints_with_velocities_pass_through_positions_and_velocities():
    times = np.array([0.0, 1.0, 2.0])
    pos = np.array([[0.0] * 6, [1.0] * 6, [0.5] * 6])
    vel = np.array([[0.0] * 6, [0.3] * 6, [0.0] * 6])
    q, qd, _ = interpolate_waypoints(times, pos, vel, np.array([0.0, 1.0, 2.0, 0.5]))
    np.testing.assert_allclose(q[:3], pos, atol=1e-12)
    np.testing.assert_allclose(qd[:3], vel, atol=1e-12)


def test_positions_only_waypoints_end_at_rest_on_the_last_point():
    """The ROS convention (joint_trajectory_controller): a trajectory ends at its last
    point with the velocity given there, zero when none is given; after it, the last
    point is held."""
    times = np.array([0.0, 0.4, 1.0])
    pos = np.zeros((3, 6))
    pos[:, 3] = np.radians([0.0, 12.0, 20.0])
    t = np.arange(0, 1501) * 1e-3
    q, qd, qdd = interpolate_waypoints(times, pos, None, t)
    assert q[1000, 3] == pytest.approx(np.radians(20.0), abs=1e-12) and q[400, 3] == pytest.approx(np.radians(12.0))
    assert qd[0, 3] == pytest.approx(0.0, abs=1e-12) and qd[1000, 3] == 0.0
    assert np.all(qd[1000:] == 0.0) and np.all(qdd[1000:] == 0.0) and np.all(q[1000:, 3] == q[1000, 3])
    # velocity is the derivative of position (to the central difference's error at the
    # waypoint, where the acceleration steps), and continuous (no step at a waypoint)
    np.testing.assert_allclose(np.gradient(q[:1000, 3], 1e-3)[2:-2], qd[2:998, 3], atol=2e-3)
    assert np.abs(np.diff(qd[:1001, 3])).max() < 0.01 * np.abs(qd[:, 3]).max()
    # a start velocity is matched (a trajectory that takes over a moving reference)
    _, qd2, _ = interpolate_waypoints(times, pos, None, t, start_velocity=np.full(6, 0.2))
    assert qd2[0, 3] == pytest.approx(0.2) and qd2[1000, 3] == 0.0


def test_positions_only_waypoints_never_leave_the_range_of_their_neighbours():
    """Between two waypoints the reference stays between them (a global cubic spline
    through 0, 30, 0, 30 deg went to 34 deg): checked on a zigzag, a plateau and random
    waypoints, sample by sample against the two waypoints of each interval."""
    rng = np.random.default_rng(7)
    cases = [
        np.radians([0.0, 30.0, 0.0, 30.0, 0.0]),
        np.radians([0.0, 10.0, 10.0, 10.0, -5.0]),
        *(np.radians(rng.uniform(-90, 90, 6)) for _ in range(20)),
    ]
    for waypoints in cases:
        times = np.cumsum(np.r_[0.0, rng.uniform(0.05, 0.5, waypoints.size - 1)])
        pos = np.zeros((waypoints.size, 6))
        pos[:, 1] = waypoints
        t = np.arange(0.0, times[-1], 1e-3)
        q, _, _ = interpolate_waypoints(times, pos, None, t)
        k = np.searchsorted(times, t, side="right") - 1
        lo = np.minimum(waypoints[k], waypoints[k + 1])
        hi = np.maximum(waypoints[k], waypoints[k + 1])
        assert np.all(q[:, 1] >= lo - 1e-12) and np.all(q[:, 1] <= hi + 1e-12), np.degrees(waypoints)


def test_waypoints_with_accelerations_pass_through_all_three():
    """Positions, velocities and accelerations given: the quintic through all three at
    each waypoint, its derivatives consistent (finite differences of the position)."""
    times = np.array([0.0, 0.5, 1.2])
    pos, vel, acc = (np.zeros((3, 6)) for _ in range(3))
    pos[:, 2], vel[:, 2], acc[:, 2] = [0.0, 0.4, 0.1], [0.0, 0.5, 0.0], [0.0, -2.0, 0.0]
    t = np.arange(0, 1201) * 1e-3
    q, qd, qdd = interpolate_waypoints(times, pos, vel, t, accelerations=acc)
    for k, tick in enumerate((0, 500, 1200)):
        assert (q[tick, 2], qd[tick, 2]) == (pytest.approx(pos[k, 2], abs=1e-12), pytest.approx(vel[k, 2], abs=1e-9))
        if tick < 1200:  # after the last point the reference holds: qdd 0
            assert qdd[tick, 2] == pytest.approx(acc[k, 2], abs=1e-9)
    away = np.abs(np.arange(2, 1198) - 500) > 3  # the jerk steps at a waypoint
    np.testing.assert_allclose(np.gradient(qd[:1200, 2], 1e-3)[2:-2][away], qdd[2:1198, 2][away], atol=1e-3)


def test_check_reference_names_each_limit_at_its_peak():
    n = 101
    t = np.arange(n) * 1e-3
    q = np.zeros((n, 6))
    qd = np.zeros((n, 6))
    qdd = np.zeros((n, 6))
    qd[:, 3] = np.radians(np.concatenate([np.linspace(0, 1200, 51), np.linspace(1200, 0, 51)[1:]]))
    reasons = check_reference(t, q, qd, qdd, PARAMS)
    assert reasons == ["joint_4 speed peaks at 1200.0 deg/s at t = 0.050 s, beyond its 180 deg/s limit (5.3)"]
    q[70, 1] = np.radians(100.0)
    assert any("joint_2 reaches 100.00 deg at t = 0.070 s" in r for r in check_reference(t, q, qd, qdd, PARAMS))
    qd[:] = 0.0
    q[:] = 0.0
    qdd[60, 5] = 5000.0
    ff = Feedforward(PARAMS, "full")
    reasons = check_reference(t, q, qd, qdd, PARAMS, ff.torques)
    # J_66 qdd = 0.01388 x 5000 = 69.4 N m; the acceleration also loads joints 2 and 4 (M couples them)
    assert any(r.startswith("joint_6 needs 69.4 N m at t = 0.060 s, beyond its 6.8 N m") for r in reasons)


@pytest.mark.parametrize("max_samples", [10**9, 97])
def test_a_reference_checked_window_by_window_gives_the_whole_reference_s_reasons(monkeypatch, max_samples):
    """A long run's reference is checked in windows (ReferenceCheck): any cut into windows
    gives the reasons the whole reference gives, at the same peaks and times; with the
    torque check subsampled (97 rows) it names the same joints, at torques at least as high
    (each window adds its own peak rows)."""
    import ddarm_control.trajectories.validation as validation

    monkeypatch.setattr(validation, "MAX_TORQUE_SAMPLES", max_samples)
    rng = np.random.default_rng(4)
    n = 1000
    t = np.arange(n) * 1e-3
    q, qd, qdd = rng.normal(0, 0.5, (n, 6)), rng.normal(0, 2.0, (n, 6)), rng.normal(0, 300.0, (n, 6))
    ff = Feedforward(PARAMS, "full")
    cases = [(q, qd, qdd), (q * 0.1, qd * 0.01, qdd)]  # range and speed; then torques alone
    for arrays in cases:
        whole = check_reference(t, *arrays, PARAMS, ff.torques)
        assert whole, "the case must break a limit"
        for cuts in ([333, 667], sorted(rng.choice(np.arange(1, n), 9, replace=False))):
            check = validation.ReferenceCheck(PARAMS, ff.torques, n)
            for a, b in zip([0, *cuts], [*cuts, n]):
                check.add(t[a:b], *(x[a:b] for x in arrays))
            if max_samples > n or " needs " not in whole[0]:  # range and speed: every row
                assert check.reasons() == whole, cuts
            else:  # subsampled: each window's peak rows are a superset of the whole's, never fewer
                named = {r.split(" needs ")[0]: float(r.split(" needs ")[1].split()[0]) for r in whole}
                found = {r.split(" needs ")[0]: float(r.split(" needs ")[1].split()[0]) for r in check.reasons()}
                assert all(found.get(j, -1) >= tau for j, tau in named.items()), (cuts, named, found)
    bad = qd.copy()
    bad[500, 2] = np.nan
    check = validation.ReferenceCheck(PARAMS, ff.torques, n)
    check.add(t[:400], q[:400], qd[:400], qdd[:400])
    check.add(t[400:], q[400:], bad[400:], qdd[400:])
    assert check.reasons() == ["velocity: NaN or infinite values"]


@pytest.mark.parametrize(
    "case,expect",
    [
        ("nan", "NaN or infinite"),
        ("times", "not strictly increasing"),
        ("range", "outside"),
        ("speed", "beyond the 180 deg/s limit"),
        ("names_missing", "missing joints"),
        ("names_unknown", "unknown joint names"),
        ("names_dup", "duplicated joint names"),
        ("length", "every point needs 6 values"),
        ("empty", "empty trajectory"),
    ],
)
def test_validator_gives_reasons(case, expect):
    names = list(PARAMS.joint_names)
    points = [{"positions": [0.0] * 6}, {"positions": [0.1] * 6}]
    times = [0.0, 1.0]
    if case == "nan":
        points[1]["positions"][2] = float("nan")
    elif case == "times":
        times = [1.0, 1.0]
    elif case == "range":
        points[1]["positions"][1] = math.radians(95)
    elif case == "speed":
        points[1]["velocities"] = [0.0, 0.0, 0.0, math.radians(200), 0.0, 0.0]
        points[0]["velocities"] = [0.0] * 6
    elif case == "names_missing":
        names = names[:5]
        points = [{"positions": [0.0] * 5}]
    elif case == "names_unknown":
        names[2] = "elbow"
    elif case == "names_dup":
        names[2] = names[1]
    elif case == "length":
        points[1]["positions"] = [0.0] * 5
    elif case == "empty":
        points, times = [], []
    traj, reasons = validate_points(names, times, points, PARAMS)
    assert traj is None and any(expect in r for r in reasons), reasons


def test_validator_reorders_known_names_and_refuses_infeasible_accelerations():
    names = list(reversed(PARAMS.joint_names))
    points = [{"positions": [0.0, 0.0, 0.0, 0.0, 0.1, 0.0]}, {"positions": [0.2, 0, 0, 0, 0.1, 0.0]}]
    traj, reasons = validate_points(names, [0.0, 1.0], points, PARAMS)
    assert not reasons and traj.positions[1, 5] == pytest.approx(0.2) and traj.positions[0, 1] == 0.1
    ff = Feedforward(PARAMS, "full")
    points = [{"positions": [0.0] * 6, "accelerations": [0, 0, 0, 0, 0, 5000.0]}] * 2
    traj, reasons = validate_points(list(PARAMS.joint_names), [0.0, 1.0], points, PARAMS, ff.torque)
    assert traj is None and any("accelerations without velocities" in r for r in reasons)
    points = [{"positions": [0.0] * 6, "velocities": [0.0] * 6, "accelerations": [0, 0, 0, 0, 0, 5000.0]}] * 2
    traj, reasons = validate_points(list(PARAMS.joint_names), [0.0, 1.0], points, PARAMS, ff.torque)
    assert traj is None and any("peak torque" in r for r in reasons)
