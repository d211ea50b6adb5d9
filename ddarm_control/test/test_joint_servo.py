"""The servo core shared by the servo node and ``ddarm simulate`` (joint_servo.py), and
the one tick clock (ticks.py)."""

from __future__ import annotations

import numpy as np
import pytest

from ddarm_control.controller import ControllerSpec, servo_config
from ddarm_control.joint_servo import JointServo, Waiting
from ddarm_control.servo import ServoLaw
from ddarm_control.ticks import TickClock, period_ns
from ddarm_control.trajectories.reference import Sampled
from ddarm_description.params import load_arm_params

PARAMS = load_arm_params()
Q = np.radians([0.0, 45.0, 0.0, 0.0, 0.0, 0.0])


def servo(joint: str = "joint_4", require_feedforward: bool = True) -> JointServo:
    return JointServo(ServoLaw(servo_config(PARAMS, ControllerSpec(), joint, Q)), 0.001, require_feedforward)


def hold(value: float, n: int = 10) -> Sampled:
    return Sampled(0, 0.001, np.full((n, 1), value), np.zeros((n, 1)), np.zeros((n, 1)))


def test_waits_for_a_reference_and_its_feedforward():
    s = servo()
    assert s.answer(0, 0.0, 0.0) is Waiting.REFERENCE
    s.set_reference(hold(0.1), 1)
    assert s.answer(0, 0.0, 0.0) is Waiting.FEEDFORWARD
    s.set_feedforward(2, np.zeros(10), False)  # for another reference
    assert s.answer(0, 0.0, 0.0) is Waiting.FEEDFORWARD
    s.feedforward_gone = True  # the node is gone: feedback alone
    assert s.answer(0, 0.0, 0.0).feedforward == 0.0


def test_at_rest_on_target_the_voltage_is_the_feedforward_torque_over_kstar():
    s = servo()
    s.set_reference(hold(0.2), 1)
    s.set_feedforward(1, np.full(10, 12.5), False)
    out = s.answer(3, 0.2, 0.0)
    assert out.error == 0.0 and out.voltage == pytest.approx(12.5 / PARAMS.kstar[3], rel=1e-12)


def test_a_tick_is_answered_once_and_repeated_without_advancing_the_state():
    s = JointServo(
        ServoLaw(
            servo_config(
                PARAMS,
                ControllerSpec(
                    joints={
                        "joint_1": __import__("ddarm_control.controller", fromlist=["JointControl"]).JointControl(
                            lag_compensator=True
                        )
                    }
                ),
                "joint_1",
                Q,
            )
        ),
        0.001,
        require_feedforward=False,
    )
    s.set_reference(hold(0.1), 1)
    first = s.answer(0, 0.0, 0.0)
    lag = s.state.lag_state
    again = s.answer(0, 0.05, 0.0)  # a re-sent state
    assert again.repeat and again.voltage == first.voltage and s.state.lag_state == lag and lag != 0.0
    assert s.answer(1, 0.0, 0.0).tick == 1 and s.state.lag_state != lag
    assert s.answer(0, 0.0, 0.0) is Waiting.STALE_STATE


def test_tick_clock_decodes_one_way():
    c = TickClock.from_rate(1000.0)
    assert c.period_ns == 1_000_000 and c.exact(2_000_000) == 2 and c.exact(2_000_001) is None
    assert c.at_or_before(2_999_999) == 2 and c.ticks_in(0.0015) == 2 and c.ns(7) == 7_000_000
    assert period_ns(3000.0) == 333_333 and TickClock.from_rate(3000.0).exact(333_333 * 5) == 5
    with pytest.raises(ValueError):
        TickClock(0)


def test_a_joint_s_own_damping_factor_designs_its_gains():
    """controller.joints.<joint>.damping_factor overrides the controller's for that joint
    only (Fig. 9's panels): its Kp is the design for that zeta, the others keep 0.95."""
    import numpy as np

    from ddarm_control.controller import ControllerSpec, JointControl, servo_config
    from ddarm_control.gains import design_gains
    from ddarm_description.params import load_arm_params

    arm = load_arm_params()
    q = np.radians([0.0, 45.0, 0.0, 0.0, 0.0, 0.0])
    spec = ControllerSpec(0.95, None, {"joint_1": JointControl(damping_factor=1.1)})
    assert servo_config(arm, spec, "joint_1", q).kp == design_gains(arm, q, 1.1)[0].kp_v_per_rad
    assert servo_config(arm, spec, "joint_4", q).kp == design_gains(arm, q, 0.95)[3].kp_v_per_rad
    assert design_gains(arm, q, 1.1)[0].kp_v_per_rad < design_gains(arm, q, 0.95)[0].kp_v_per_rad


def window(start: int, n: int, end: int) -> Sampled:
    """Ticks start..start+n-1 of a reference whose value at tick k is k mrad, ending at end."""
    k = np.arange(start, start + n, dtype=float)[:, None]
    return Sampled(start, 0.001, k * 1e-3, np.zeros((n, 1)), np.zeros((n, 1)), end)


def test_a_tick_past_the_window_waits_for_the_next_one_and_the_end_holds():
    """A reference in windows: the tick past the held window waits (never the last
    sample's value), the next window answers it with its own sample; past end_tick the
    last sample holds; the feedforward's own window is looked up by its own start."""
    s = servo()
    s.set_reference(window(0, 10, 24), 1)
    s.set_feedforward(1, np.full(10, 1.0), False, 0, 24)
    assert s.answer(9, 0.0, 0.0).reference_position == pytest.approx(9e-3)
    assert s.answer(10, 0.0, 0.0) is Waiting.REFERENCE  # not 9 mrad again
    s.set_reference(window(8, 10, 24), 1)  # the next window (overlapping)
    assert s.answer(10, 0.0, 0.0) is Waiting.FEEDFORWARD  # its torques not yet here
    s.set_feedforward(1, np.full(10, 2.0), False, 8, 24)
    out = s.answer(10, 0.0, 0.0)
    assert out.reference_position == pytest.approx(10e-3) and out.feedforward == pytest.approx(2.0 / PARAMS.kstar[3])
    s.set_reference(window(16, 9, 24), 1)  # the last window: 16..24
    s.set_feedforward(1, np.full(9, 3.0), False, 16, 24)
    assert s.answer(30, 0.0, 0.0).reference_position == pytest.approx(24e-3)  # after the end it holds


def test_the_window_schedule_sends_each_window_when_the_clock_reaches_it():
    """WindowSchedule (the trajectory node's rule): windows of 50 ticks and 10 of overlap
    over ticks 0..600, each sent once when the clock reaches its start; together they hold
    every tick, and each holds the next window's first 10 ticks."""
    from ddarm_control.trajectories.reference import WindowSchedule

    plan = WindowSchedule(0, 600, 50, 10)
    sent = {tick: plan.due(tick) for tick in range(0, 700)}
    windows = [w for tick in sorted(sent) for w in sent[tick]]
    assert sent[0] == [(0, 60)] and sent[49] == [] and sent[50] == [(50, 60)]
    assert windows[-1] == (550, 51) and len(windows) == 12  # 550..600, the end
    covered = set().union(*(range(a, a + n) for a, n in windows))
    assert covered == set(range(601))
    assert all(a + n - 1 >= b + 9 for (a, n), (b, _) in zip(windows, windows[1:]))
    late = WindowSchedule(100, 120, 50, 10)  # a user's reference from tick 100: one window
    assert late.due(90) == [(100, 21)] and late.due(200) == []


def test_a_fenced_reference_holds_the_servo_at_the_start_tick_and_the_take_over_has_no_jump():
    """The trajectory node's take-over (trajectory.fence, resumed, joined): a servo
    holding the fence answers up to the tick before the start and waits at the start;
    lifted (``resumed``), it answers on; the new reference, joined to the old one's
    samples up to the start, gives the servo the old reference there (no jump) and the
    new one from the start tick."""
    from ddarm_control.trajectories.reference import Reference, Sinusoid, WindowSchedule
    from ddarm_control.trajectories.waypoints import fence, joined, resumed

    period = 0.001
    old = Reference((0.0,) * 6, (Sinusoid(3, 0.2, 1.0),))  # a moving reference
    schedule = WindowSchedule(0, 2000, 8192, 2048)
    schedule.due(0)
    sample = lambda a, n: old.sample(n, period, a)  # noqa: E731
    now, start = 300, 400
    s = servo(require_feedforward=False)
    s.set_reference(fence(sample, schedule, now, start).joint(3), 1)
    for k in range(now, start):
        assert s.answer(k, 0.0, 0.0).reference_position == pytest.approx(old.sample(1, period, k).position[0, 3])
    assert s.answer(start, 0.0, 0.0) is Waiting.REFERENCE
    lifted = servo(require_feedforward=False)
    lifted.set_reference(resumed(sample, schedule, now).joint(3), 1)
    assert all(not isinstance(lifted.answer(k, 0.0, 0.0), Waiting) for k in range(now, 2100))  # on, and held
    new_part = Sampled(start, period, np.full((50, 6), 0.5), np.zeros((50, 6)), np.zeros((50, 6)))
    guard = fence(sample, schedule, now, start)
    taken = servo(require_feedforward=False)
    taken.set_reference(
        joined(Sampled(now, period, guard.position, guard.velocity, guard.acceleration), new_part).joint(3), 2
    )
    assert taken.answer(now + 20, 0.0, 0.0).reference_position == pytest.approx(
        old.sample(1, period, now + 20).position[0, 3]
    )  # before the start: the old one's
    assert taken.answer(start, 0.0, 0.0).reference_position == 0.5  # from it: the new one's
    # after the old reference's end a fence still holds the servo at the start tick
    late = fence(sample, schedule, 2500, 2600)
    assert late.row(2599) == 99 and late.row(2600) is None
    lifted_late = resumed(sample, schedule, 2500)
    assert lifted_late.row(2600) == 0  # lifted there: it holds
    # a window never says its reference ends before its own last row (a message that did
    # was refused by every servo, which then waited at the fence for ever)
    for window in (late, lifted_late, resumed(sample, schedule, now)):
        assert window.end_tick >= window.start_tick + window.num_samples - 1


def test_a_joint_s_servo_choice_through_the_servo_node_s_parameters_builds_the_spec_s_servo():
    """The launcher writes each joint's JointServoChoice as its servo node's parameters,
    the node builds its servo from them (simulate from the choice itself): the servo
    ``servo_config`` makes of the whole controller spec, per joint, with each override."""
    from ddarm_control.controller import JointControl, JointServoChoice
    from ddarm_description.strict_yaml import from_parameters, to_parameters

    spec = ControllerSpec(
        1.05,
        None,
        {
            "joint_1": JointControl(damping_factor=0.8, lag_compensator=True),
            "joint_2": JointControl(kp_v_per_rad=120.0, kv_v_s_per_rad=3.5, brake=False),
        },
    )
    for joint in PARAMS.joint_names:
        choice = JointServoChoice.of(spec, joint, Q, payload_kg=2.0)
        back = from_parameters(JointServoChoice, to_parameters(choice), "test")
        assert back == choice
        assert back.config(PARAMS, joint) == servo_config(PARAMS, spec, joint, Q, 2.0), joint
    assert JointServoChoice.of(spec, "joint_2", Q).config(PARAMS, "joint_2").kp == 120.0
