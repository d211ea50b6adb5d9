"""A user's trajectory on /ddarm/joint_trajectory through a launched, recorded graph:
followed to rest on target, several in one run analysed each over its own ticks, one
beyond the limits refused with its peak named and the arm left where it is."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ddarm_control.controller import ControllerSpec, servo_config
from ddarm_description.params import load_arm_params
from ddarm_sim.analysis.bag_tape import bag_to_tape
from ddarm_sim.recording.bag import read_messages
from ddarm_sim.testing import HOLD_Q0_DEG, launch_hold

pytestmark = pytest.mark.ros
PARAMS = load_arm_params()
Q0_DEG = list(HOLD_Q0_DEG)


def positions_only(joint_4_deg: float, at_s: float) -> JointTrajectory:
    """One waypoint, positions only: joint_4 to ``joint_4_deg`` at ``at_s``, the others held."""
    q = [math.radians(x) for x in Q0_DEG]
    q[3] = math.radians(joint_4_deg)
    sec, frac = divmod(at_s, 1.0)
    return JointTrajectory(
        joint_names=list(PARAMS.joint_names),
        points=[
            JointTrajectoryPoint(positions=q, time_from_start=Duration(sec=int(sec), nanosec=int(round(frac * 1e9))))
        ],
    )


def test_user_trajectories_end_at_rest_are_analysed_each_and_a_bad_one_is_refused(ros_domain, tmp_path):
    # the container layout: the fastest, and a user's trajectory reaches its trajectory node
    # through DDS as in any layout (no node of the graph publishes that topic). Each is sent
    # when the one before has ended and settled, by the start tick its acceptance named: at
    # 10x real time and more a trajectory can reach the node a simulated second or two after
    # it was sent, so times counted from the sending let the next one come while the one
    # before still ran. 15 s leaves room for three such delays.
    import re

    from ddarm_sim.runs.scenario import load_scenario

    launch, run, clock, status, pub = launch_hold(ros_domain, tmp_path, 15.0, "--layout", "container")
    period_s = load_scenario(tmp_path / "hold.yaml").period_s
    probe = ros_domain.probe

    def sim_s() -> float:
        return clock[-1].clock.sec + clock[-1].clock.nanosec * 1e-9 if clock else -1.0

    def send(traj: JointTrajectory, after_s: float, expect: str) -> str:
        assert probe.spin_until(lambda: sim_s() >= after_s, 120), launch.log()[-3000:]
        n = len(status)
        pub.publish(traj)
        assert probe.spin_until(lambda: any(expect in s.message for m in status[n:] for s in m.status), 60)
        return next(s.message for m in status[n:] for s in m.status if expect in s.message)

    def settled_s(accepted: str, move_s: float) -> float:
        """When a move accepted so (from its start tick) has ended and joint 4 settled:
        it settles in a few of its step delay times (57 ms, 5.2), 0.5 s is ample."""
        return int(re.search(r"from tick (\d+)", accepted).group(1)) * period_s + move_s + 0.5

    assert probe.wait_for_subscribers(pub, 1, 60)
    second = send(positions_only(20.0, 1.0), 0.2, "as reference 2")  # 0 -> 20 deg in 1 s
    third = send(positions_only(5.0, 1.0), settled_s(second, 1.0), "as reference 3")  # 20 -> 5 deg in 1 s
    refused = send(positions_only(65.0, 0.05), settled_s(third, 1.0), "refused trajectory")  # 60 deg in 50 ms
    assert "joint_4 speed peaks at" in refused and "beyond its 180 deg/s limit" in refused, refused
    assert launch.wait(120) and launch.returncode == 0, launch.log()[-3000:]

    windows = [(t, m) for _, t, m in read_messages(run / "bag", {"/ddarm/reference"})]
    references = {m.reference_id: m for _, m in windows}
    assert sorted(references) == [1, 2, 3]  # the refused one never went out
    said = [s.message for m in status for s in m.status]
    for rid in (2, 3):  # each ends at rest, exactly
        vel = np.asarray(references[rid].velocity).reshape(-1, 6)
        sent = [(t, m.start_tick, len(m.velocity) // 6, m.velocity[-3]) for t, m in windows if m.reference_id == rid]
        assert np.all(vel[-1] == 0.0), (rid, sent, said)  # (log time, start tick, samples, last joint_4 speed)
    tape = bag_to_tape(run / "bag")
    cfg = servo_config(PARAMS, ControllerSpec(), "joint_4", np.radians(Q0_DEG))
    # at rest the servo holds against Coulomb friction: |error| <= f_c / (K* Kp), plus an encoder step
    bound = PARAMS.coulomb_friction[3] / (cfg.kstar * cfg.kp) + PARAMS.encoder_step[3]
    assert abs(tape.true_position[-1, 3] - math.radians(5.0)) <= bound
    assert tape.reference_velocity[-1, 3] == 0.0 and abs(tape.true_velocity[-1, 3]) < math.radians(0.5)
    # each tick is analysed against the reference its servo followed: reference - measured = the
    # error the servo itself reported in its command for that tick
    commands = {int(m.tick): m for _, _, m in read_messages(run / "bag", {"/ddarm/joint_4/command"})}
    ks = sorted(k for k in commands if k < len(tape.time_s))
    err = np.array([commands[k].error for k in ks])
    np.testing.assert_allclose(tape.reference_position[ks, 3] - tape.position[ks, 3], err, atol=1e-12)
    assert {int(commands[k].reference_id) for k in ks} == {1, 2, 3}


def test_the_first_trajectory_under_load_is_followed_from_its_announced_start_tick(ros_domain, tmp_path):
    """The first trajectory of a run, sent to a composed graph while two busy loops take
    the cores: the servos follow it from the start tick the trajectory node announced,
    never part-way. From the bag: the reference the joint_4 servo followed at each tick
    (its command's error plus the measured position it was given) is, from the announced
    tick on, the accepted reference's sample of that tick, and up to it the hold's."""
    import re
    import subprocess

    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        launch, run, clock, status, pub = launch_hold(ros_domain, tmp_path, 2.5)
        probe = ros_domain.probe
        assert probe.wait_for_subscribers(pub, 1, 60)
        assert probe.spin_until(lambda: clock and clock[-1].clock.nanosec >= 300_000_000, 180), launch.log()[-3000:]
        pub.publish(positions_only(10.0, 0.5))
        assert probe.spin_until(lambda: any("as reference 2" in s.message for m in status for s in m.status), 120)
        assert launch.wait(300) and launch.returncode == 0, launch.log()[-3000:]
    finally:
        for p in busy:
            p.kill()
            p.wait()
    messages = [s.message for m in status for s in m.status]
    accepted = next(m for m in messages if "as reference 2" in m)
    start = int(re.search(r"from tick (\d+)", accepted).group(1))
    assert not any("part-way" in m for m in messages), messages
    new = [m for _, _, m in read_messages(run / "bag", {"/ddarm/reference"}) if m.reference_id == 2]
    first = int(new[0].start_tick)
    target = np.asarray(new[0].position).reshape(-1, 6)[:, 3]
    states = {
        int(m.header.stamp.sec * 1000 + m.header.stamp.nanosec // 1_000_000): m
        for _, _, m in read_messages(run / "bag", {"/joint_states"})
    }
    commands = {int(m.tick): m for _, _, m in read_messages(run / "bag", {"/ddarm/joint_4/command"})}
    followed = {k: c.error + states[k].position[3] for k, c in commands.items() if k in states}
    after = [k for k in sorted(followed) if start <= k < first + target.size]
    assert after and after[0] == start
    np.testing.assert_allclose([followed[k] for k in after], target[np.array(after) - first], atol=1e-9)
    assert all(int(commands[k].reference_id) == 2 for k in after)
    hold = math.radians(Q0_DEG[3])
    assert all(abs(followed[k] - hold) < 1e-9 for k in sorted(followed) if k < start)  # no step before it
    assert target[start + 50 - first] > hold  # and it moves after it
    from ddarm_sim.analysis.report import analyze_bag

    report = analyze_bag(run / "bag").read_text()  # the report names the trajectory it took
    assert f"user trajectories: accepted trajectory of 1 points from tick {start} as reference 2" in report
