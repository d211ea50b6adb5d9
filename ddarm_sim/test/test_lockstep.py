"""The plant node's rules of time, as pure drivers (ddarm_sim.stepping): start-up,
the lockstep barrier, re-sends, faults, a failing step, realtime freshness."""

from __future__ import annotations

import numpy as np
import pytest

from ddarm_description.params import load_arm_params
from ddarm_sim.plant.plant import Plant, PlantConfig
from ddarm_sim.stepping.driver import (
    Fault,
    Finished,
    GraphReady,
    Publish,
    Readiness,
    RecorderLost,
    Resend,
    StartupFailed,
    Timing,
)
from ddarm_sim.stepping.lockstep import LockstepBarrier, LockstepDriver, Offer
from ddarm_sim.stepping.realtime import RealtimeDriver

PARAMS = load_arm_params()
Q0 = np.radians([0.0, 45.0, 0.0, 0.0, 0.0, 0.0])
READY = lambda: Readiness(subscribers=2, recorder_ready=True)  # noqa: E731 (what the node hands over)
U = [0.5, -0.2, 0.1, 0.3, -0.05, 0.02]


def driver(**kw) -> LockstepDriver:
    kw.setdefault("min_subscribers", 2)
    return LockstepDriver(Plant(PARAMS, PlantConfig(), Q0), Timing(resend_s=0.01, fault_s=1.0, startup_s=60.0), **kw)


def started(**kw) -> LockstepDriver:
    d = driver(**kw)
    actions = d.on_timer(0.0, READY)
    assert [type(a) for a in actions] == [Publish, GraphReady] and actions[0].measurement.tick == 0
    return d


def kinds(actions) -> list[type]:
    return [type(a) for a in actions]


def test_start_up_waits_for_subscribers_and_the_recorder_re_sending_tick_0():
    d = driver()
    assert d.on_timer(0.0, lambda: Readiness(1, False)) == []  # too few subscribers
    first = d.on_timer(0.001, lambda: Readiness(2, False))
    assert kinds(first) == [Publish] and first[0].measurement.tick == 0  # tick 0 goes out
    assert d.on_timer(0.005, lambda: Readiness(2, False)) == []  # within resend_s: nothing
    assert kinds(d.on_timer(0.02, lambda: Readiness(2, False))) == [Publish]  # re-sent
    offer, actions = d.on_command(0.021, 0, 0, 1.0)
    assert offer is None and actions == []  # not running yet: ignored
    assert kinds(d.on_timer(0.022, lambda: Readiness(2, True))) == [GraphReady]
    assert d.graph_ready and not d.finished


def test_a_graph_never_ready_fails_the_run_after_the_start_up_timeout():
    d = driver()
    assert d.on_timer(59.0, lambda: Readiness(0, False)) == []
    assert kinds(d.on_timer(61.0, lambda: Readiness(0, False))) == [StartupFailed]
    assert d.finished and d.on_timer(62.0, READY) == []


def test_the_tick_advances_on_the_sixth_command_with_exactly_those_voltages():
    d = started()
    for i in range(5):
        assert d.on_command(0.1, i, 0, U[i]) == (Offer.ACCEPTED, [])
    offer, actions = d.on_command(0.1, 5, 0, U[5])
    assert offer is Offer.ACCEPTED and kinds(actions) == [Publish]
    m = actions[0].measurement
    twin = Plant(PARAMS, PlantConfig(), Q0).step(np.array(U))  # the same step, directly
    assert m.tick == 1 and np.array_equal(m.true_position, twin.true_position)
    assert np.array_equal(m.voltage, twin.voltage) and d.barrier.tick == 1


def test_commands_for_other_ticks_duplicates_and_nan_are_not_applied():
    d = started()
    assert d.on_command(0.1, 0, 1, 1.0)[0] is Offer.FUTURE
    assert d.on_command(0.1, 0, 0, float("nan"))[0] is Offer.NOT_FINITE
    assert d.on_command(0.1, 0, 0, U[0])[0] is Offer.ACCEPTED
    assert d.on_command(0.1, 0, 0, 99.0)[0] is Offer.DUPLICATE
    assert d.on_command(0.1, 7, 0, 1.0)[0] is Offer.WRONG_JOINT
    for i in range(1, 6):
        _, actions = d.on_command(0.1, i, 0, U[i])
    assert d.on_command(0.2, 0, 0, 1.0)[0] is Offer.STALE
    twin = Plant(PARAMS, PlantConfig(), Q0).step(np.array(U))
    assert np.array_equal(actions[0].measurement.true_velocity, twin.true_velocity)


def test_a_joint_that_never_sends_a_command_fails_the_start_naming_it():
    d = started()
    for i in (0, 1, 2, 4, 5):
        d.on_command(0.0, i, 0, U[i])
    assert kinds(d.on_timer(59.0, READY)) in ([], [Resend])
    actions = d.on_timer(61.0, READY)
    assert kinds(actions) == [StartupFailed] and actions[0].silent == (3,)
    assert d.finished and d.barrier.tick == 0


def test_a_graph_not_ready_names_the_joints_that_never_answered():
    d = driver()
    d.on_timer(0.0, lambda: Readiness(2, False))
    d.on_command(0.01, 0, 0, U[0])  # heard before the graph is ready (not taken)
    actions = d.on_timer(61.0, lambda: Readiness(2, False))
    assert kinds(actions) == [StartupFailed] and actions[0].silent == (1, 2, 3, 4, 5)


def test_missing_commands_are_re_sent_then_faulted_to_u_0():
    d = started()
    d.on_command(0.0, 0, 0, U[0])
    for i in range(1, 6):
        if i != 3:
            d.on_command(0.0, i, 0, U[i])
    assert d.on_command(0.0, 3, 0, float("nan"))[0] is Offer.NOT_FINITE  # there, but no valid command
    assert kinds(d.on_timer(0.005, READY)) == []
    assert kinds(d.on_timer(0.02, READY)) == [Resend] and d.resends == 1
    # before the first step the fault waits for startup_s, then for fault_s
    actions = d.on_timer(61.0, READY)
    assert kinds(actions) == [Fault, Publish] and actions[0].joints == (3,)
    m = actions[1].measurement
    assert m.voltage[3] == 0.0 and m.faulted[3] and not m.faulted[0]
    for i in range(6):
        if i != 3:
            d.on_command(61.0, i, 1, U[i])  # joint 3 stays faulted: no hold-up
    assert d.barrier.tick == 2
    assert kinds(d.on_timer(61.5, READY)) in ([], [Resend])
    assert kinds(d.on_timer(62.1, READY))[0] is Fault  # after a step: fault_s (1 s)


def test_a_tick_that_waits_is_re_sent_ever_less_often_and_a_new_tick_starts_again_at_resend_s():
    """Re-sends of one tick after 10, 20, 40, 80, 160 ms, then every 250 ms (a quarter of
    fault_s): 10 in the 1.8 s a tick waits, not the 180 of a fixed 10 ms; the next tick's
    first re-send comes 10 ms after it again."""
    d = started()
    t, times = 0.0, []
    while t < 1.8:  # a 1 ms timer, nothing answered
        t = round(t + 0.001, 6)
        if d.barrier.ready() or d.finished:
            break
        if kinds(d.on_timer(t, READY)) == [Resend]:
            times.append(t)
    gaps = np.diff([0.0, *times])
    assert np.allclose(gaps, [0.011, 0.021, 0.041, 0.081, 0.161] + [0.251] * 5, atol=1.1e-3), gaps
    assert kinds(tick_all(d, t)) == [Publish] and d.tick_resends == 0
    assert kinds(d.on_timer(t + 0.009, READY)) == [] and kinds(d.on_timer(t + 0.011, READY)) == [Resend]


def tick_all(d: LockstepDriver, now: float) -> list:
    """Every joint's command for the current tick; the actions of the last one."""
    tick = d.barrier.tick
    return [d.on_command(now, i, tick, U[i])[1] for i in range(6)][-1]


def test_the_plant_waits_for_a_recorder_that_falls_behind_then_goes_on_without_losing_a_tick():
    d = started(recorder_window=3)
    for _k in range(3):  # ticks 1..3: within 3 of tick 0
        assert kinds(tick_all(d, 0.1)) == [Publish]
    assert d.barrier.tick == 3 and tick_all(d, 0.1) == []  # tick 4 would be 4 ahead: held
    assert d.held and d.holds == 1
    assert d.on_timer(5.0, READY) == []  # held: no re-send, no fault
    assert d.on_recorded(5.1, 0) == []  # no progress: still held
    actions = d.on_recorded(5.2, 2)  # the recorder has caught up to tick 2
    assert kinds(actions) == [Publish] and actions[0].measurement.tick == 4
    assert d.barrier.tick == 4 and not d.held
    twin = Plant(PARAMS, PlantConfig(), Q0)  # the hold changes nothing but timing
    for _ in range(4):
        m = twin.step(np.array(U))
    assert np.array_equal(actions[0].measurement.true_position, m.true_position)


def test_a_progress_message_ahead_of_the_plant_is_no_recorders_and_keeps_the_flow_control():
    """A forged or corrupt /ddarm/recorder/progress (a tick the plant has not published)
    must not let the plant run ahead of a recorder that has not written it (the bag would
    then lose ticks from full queues)."""
    d = started(recorder_window=3)
    for _k in range(3):
        tick_all(d, 0.1)
    assert tick_all(d, 0.1) == [] and d.held  # tick 4 waits for the recorder
    assert d.on_recorded(0.2, 10**9) == [] and d.held and d.forged_progress == 1
    assert d.recorded == 0  # what the recorder really has is unchanged
    assert kinds(d.on_recorded(0.3, 2)) == [Publish]  # the recorder's own progress still counts


def test_a_finished_plant_knows_whether_the_recorder_has_its_last_ticks():
    """The plant's last ticks are within the window ahead of the recorder when the run
    ends: the node waits until the recorder reports the last one (a lagging recorder on a
    loaded machine otherwise lost them when the launcher stopped the graph: seen, 18 ticks)."""
    d = started(recorder_window=5, n_ticks=3)
    for _ in range(3):
        tick_all(d, 0.1)
    assert d.finished and d.barrier.tick == 3
    assert not d.recorder_has_all  # the recorder has reported tick 0 only
    d.on_recorded(0.2, 2)
    assert not d.recorder_has_all
    d.on_recorded(0.3, 3)
    assert d.recorder_has_all
    assert started(n_ticks=3).recorder_has_all  # no flow control: nothing to wait for


def test_a_silent_recorder_is_given_up_after_its_timeout_and_the_run_goes_on():
    d = started(recorder_window=1)
    assert kinds(tick_all(d, 0.0)) == [Publish]
    assert tick_all(d, 0.0) == []  # tick 2: held
    assert d.on_timer(9.0, READY) == []  # within recorder_s (10 s)
    actions = d.on_timer(10.5, READY)
    assert kinds(actions) == [RecorderLost, Publish] and actions[0].recorded == 0
    assert d.recorder_window is None and kinds(tick_all(d, 10.6)) == [Publish]  # no hold any more
    with pytest.raises(ValueError, match="recorder_window"):
        driver(recorder_window=0)


def test_a_stall_of_the_plant_itself_is_not_the_servos_silence():
    """1.5 s without the plant running (excused by the node): the commands that waited
    meanwhile are taken, and no joint is faulted for the plant's own stall."""
    d = started()
    assert kinds(tick_all(d, 0.0)) == [Publish]  # running: fault_s (1 s) applies
    for i in range(5):
        d.on_command(0.0, i, 1, U[i])
    assert d.on_timer(0.004, READY) == []
    d.excuse(1.5)  # the node found it had not run
    assert kinds(d.on_timer(1.505, READY)) in ([], [Resend])  # no fault: 0.005 s of silence
    assert kinds(d.on_command(1.506, 5, 1, U[5])[1]) == [Publish] and d.stalls == 1
    assert not d.barrier.faulted.any()
    assert kinds(d.on_timer(3.0, READY))[0] is Fault  # a real silence still is one


def test_an_updated_fault_timeout_takes_effect():
    d = started()
    for i in range(6):
        d.on_command(0.0, i, 0, U[i])
    d.timing.fault_s = 0.05
    assert kinds(d.on_timer(0.06, READY))[0] is Fault


def test_a_step_that_raises_leaves_the_barrier_on_its_tick():
    d = started()
    real_step = d.plant.step

    def failing(*a, **kw):
        raise FloatingPointError("diverged")

    d.plant.step = failing
    for i in range(5):
        d.on_command(0.0, i, 0, U[i])
    with pytest.raises(FloatingPointError):
        d.on_command(0.0, 5, 0, U[5])
    assert d.barrier.tick == 0 and d.plant.state.tick == 0
    d.plant.step = real_step
    offer, actions = d.on_command(0.002, 5, 0, U[5])  # the tick's commands are still held: a
    assert offer is Offer.DUPLICATE and kinds(actions) == [Publish]  # re-sent one steps it once
    assert d.barrier.tick == 1 and d.plant.state.tick == 1


def test_the_run_finishes_after_n_ticks():
    d = started(n_ticks=2)
    for k in range(2):
        for i in range(6):
            _, actions = d.on_command(0.0, i, k, 0.0)
    assert kinds(actions) == [Publish, Finished] and actions[1].tick == 2 and d.finished


def test_after_the_last_tick_its_answers_are_taken_never_stepped_and_the_plant_knows_when_all_are_in():
    """The plant stops once every servo has answered the last tick (their commands are
    out, so the recorder gets them), not after a fixed wait; a faulted joint does not hold
    it back; nothing is stepped or re-sent after the end."""
    d = started(n_ticks=1)
    tick_all(d, 0.0)
    assert d.finished and d.barrier.tick == 1 and not d.last_tick_answered
    for i in range(5):
        assert d.on_command(0.1, i, 1, U[i]) == (Offer.ACCEPTED, [])
        assert not d.last_tick_answered
    assert d.on_command(0.1, 5, 0, U[5]) == (Offer.STALE, [])  # an answer to a re-send of tick 0
    assert d.on_timer(5.0, READY) == [] and d.plant.state.tick == 1  # no fault, no re-send, no step
    assert d.on_command(5.0, 5, 1, U[5]) == (Offer.ACCEPTED, []) and d.last_tick_answered
    assert d.plant.state.tick == 1
    faulted = started(n_ticks=2)
    tick_all(faulted, 0.0)
    for i in range(5):
        faulted.on_command(0.0, i, 1, U[i])
    assert kinds(faulted.on_timer(1.5, READY)) == [Fault, Publish, Finished]  # joint 6 faulted
    for i in range(5):
        faulted.on_command(1.6, i, 2, U[i])
    assert faulted.last_tick_answered


def test_realtime_applies_fresh_commands_and_faults_stale_ones():
    d = RealtimeDriver(Plant(PARAMS, PlantConfig(), Q0), Timing(command_max_age_s=0.01), min_subscribers=0)
    assert kinds(d.on_period(0.0, READY)) == [Publish, GraphReady]
    for i in range(6):
        assert d.on_command(1.0, i, U[i])
    assert not d.on_command(1.0, 0, float("inf"))
    m = d.on_period(1.005, READY)[0].measurement
    assert not m.faulted.any() and np.array_equal(m.voltage, np.array(U))
    m = d.on_period(1.02, READY)[0].measurement  # every command 20 ms old
    assert m.faulted.all() and not m.voltage.any() and d.faulted_ticks == 1


def test_realtime_counts_fresh_stale_and_missing_commands_and_their_ages():
    d = RealtimeDriver(Plant(PARAMS, PlantConfig(), Q0), Timing(command_max_age_s=0.01), min_subscribers=0)
    d.on_period(0.0, READY)
    for i in range(6):
        d.on_command(1.000, i, U[i])
    d.on_period(1.001, READY)  # 6 fresh, 1 ms old
    d.on_command(1.0015, 0, U[0])
    d.on_period(1.002, READY)  # joint 0 fresh (0.5 ms), 5 stale (2 ms)
    d.on_period(1.0105, READY)  # joint 0 stale (9 ms), 5 missing (10.5 ms > 10 ms)
    f = d.freshness
    assert (f.fresh, f.stale, f.missing) == (7, 6, 5)
    assert f.age_counts.sum() == 13
    assert f.age_percentile_ms(50) == pytest.approx(1.005, abs=0.01)  # 7 of 13 ages are <= 1 ms
    assert f.age_percentile_ms(99) == pytest.approx(9.005, abs=0.01)
    assert f.figures() == {
        "fresh": 7,
        "stale": 6,
        "missing": 5,
        "age_p50_ms": f.age_percentile_ms(50),
        "age_p99_ms": f.age_percentile_ms(99),
    }


def test_barrier_pending_does_not_move_until_commit():
    b = LockstepBarrier()
    for i in range(6):
        b.offer(i, 0, float(i))
    u, faulted = b.pending()
    assert b.tick == 0 and list(u) == [0, 1, 2, 3, 4, 5] and not faulted.any()
    b.commit()
    assert b.tick == 1 and not b.ready()


def test_domain_ids_held_by_one_run_are_not_handed_to_another():
    """Two processes (here: two claims) never get the same domain while it is held."""
    import subprocess
    import sys

    from ddarm_sim.runs.processes import claim_domain

    held = [claim_domain() for _ in range(5)]
    ids = {lease.id for lease in held}
    assert len(ids) == 5
    other = subprocess.run(
        [
            sys.executable,
            "-c",
            "from ddarm_sim.runs.processes import claim_domain as c; print(' '.join(str(c().id) for _ in range(20)))",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert other.returncode == 0, other.stderr
    assert not ids & {int(x) for x in other.stdout.split()}
    for lease in held:
        lease.release()
