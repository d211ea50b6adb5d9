"""The FollowJointTrajectory action (control_msgs, as MoveIt sends it) against a launched
graph, from another process with rclpy's ActionClient: a goal reaches SUCCESSFUL within
its tolerances, with feedback on simulated time; goals DDArm must refuse abort at once
with INVALID_GOAL and the reason, the arm not moving; a goal tolerance with a short
goal_time and a path tolerance the arm cannot hold abort with their codes; a newer goal
preempts the running one; a cancel brings the arm to rest. The interfaces are Jazzy's
(their type hashes)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from builtin_interfaces.msg import Duration, Time
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ddarm_description.params import load_arm_params
from ddarm_sim.analysis.bag_tape import bag_to_tape
from ddarm_sim.testing import HOLD_Q0_DEG, TAPE_FIELDS, launch_hold

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]
NAMES = list(load_arm_params().joint_names)
ACTION = "/arm_controller/follow_joint_trajectory"

#: RIHS01 hashes of control_msgs 5.x as a Jazzy-era build generated them: read from a
#: public workspace's build of ros-controls/control_msgs (its rosidl_generator_c
#: follow_joint_trajectory__description.c), independent of this package's build
PUBLISHED_HASHES = {
    "control_msgs/action/FollowJointTrajectory": "738ebcb7a2d7cfa42f9f1001cc99ce3a4383d1cfe508015d9be8485e4b1c66f6",
    "control_msgs/action/FollowJointTrajectory_Feedback": (
        "3fd0aaecf71725121ae1ff7f01098a5e0da581e672be18a6b2c286cb43d96b49"
    ),
    "control_msgs/msg/JointTolerance": "c254f9cece0f3b733017b6990fd46d1326e25242d6b8844398c97d9a88e7d648",
    "control_msgs/msg/JointComponentTolerance": "739ea7566931944d33830fa10f1bf5e7a7fbdc3172bce7a7eaac642bd6e3ffa4",
}


def test_control_msgs_type_hashes_are_the_published_ones():
    from ament_index_python.packages import get_package_share_directory

    share = Path(get_package_share_directory("control_msgs"))
    found = {}
    for f in ("action/FollowJointTrajectory", "msg/JointTolerance", "msg/JointComponentTolerance"):
        for entry in json.loads((share / f"{f}.json").read_text())["type_hashes"]:
            found[entry["type_name"]] = entry["hash_string"]
    for type_name, expected in PUBLISHED_HASHES.items():
        assert found[type_name] == f"RIHS01_{expected}", type_name


def goal(joint_4_deg: float, at_s: float, names=None, **fields):
    from control_msgs.action import FollowJointTrajectory

    q = [math.radians(x) for x in HOLD_Q0_DEG]
    q[3] = math.radians(joint_4_deg)
    names = list(names or NAMES)
    g = FollowJointTrajectory.Goal(**fields)
    g.trajectory.joint_names = names
    sec, frac = divmod(at_s, 1.0)
    g.trajectory.points = [
        JointTrajectoryPoint(
            positions=[q[NAMES.index(n)] if n in NAMES else 0.0 for n in names],
            time_from_start=Duration(sec=int(sec), nanosec=round(frac * 1e9)),
        )
    ]
    return g


class Client:
    def __init__(self, ros_domain) -> None:
        from control_msgs.action import FollowJointTrajectory
        from rclpy.action import ActionClient

        self.probe = ros_domain.probe
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        self.client = ActionClient(self.probe.node, FollowJointTrajectory, ACTION)
        assert self.probe.spin_until(lambda: self.client.server_is_ready(), 90)
        # the feedback topic itself, not ActionClient's feedback_callback: rclpy drops the
        # callback once the result is taken, and with it every feedback still queued behind
        # it (the probe takes /clock too, so it may lag the graph by many messages)
        self._feedback = self.probe.subscribe(
            FollowJointTrajectory.Impl.FeedbackMessage,
            f"{ACTION}/_action/feedback",
            QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE),
        )

    def send(self, g):
        return self.send_together(g)[0]

    def send_together(self, *goals) -> list:
        """The goals' handles, their requests sent back to back (none waits for another's
        acceptance)."""
        futures = [self.client.send_goal_async(g) for g in goals]
        assert self.probe.spin_until(lambda: all(f.done() for f in futures), 30)
        handles = [f.result() for f in futures]
        assert all(h.accepted for h in handles)  # every goal is accepted, then checked
        return handles

    def feedback(self, handle) -> list:
        """Every feedback of ``handle``'s goal the server published, once it has stopped:
        none new for 0.5 s (the server publishes a goal's last feedback before its result)."""
        count = -1
        while self.probe.spin_until(lambda: len(self._feedback) != count, 0.5):
            count = len(self._feedback)
        uuid = bytes(handle.goal_id.uuid)
        return [m.feedback for m in self._feedback if bytes(m.goal_id.uuid) == uuid]

    def result(self, handle, timeout: float = 120.0):
        future = handle.get_result_async()
        assert self.probe.spin_until(lambda: future.done(), timeout)
        return future.result()


@pytest.mark.parametrize("layout", ["container", "composed"])
def test_goals_succeed_are_refused_with_reasons_abort_on_tolerances_and_preempt(ros_domain, tmp_path, layout):
    from action_msgs.msg import GoalStatus
    from control_msgs.action import FollowJointTrajectory
    from control_msgs.msg import JointTolerance

    R = FollowJointTrajectory.Result
    launch, run, clock, status, _ = launch_hold(ros_domain, tmp_path, 120.0, "--layout", layout)
    client = Client(ros_domain)

    # a goal within the limits: SUCCESSFUL within DDArm's default tolerances, feedback on the way
    handle = client.send(goal(10.0, 1.0))
    done = client.result(handle)
    assert (done.status, done.result.error_code) == (GoalStatus.STATUS_SUCCEEDED, R.SUCCESSFUL), done.result
    # the result may come before the last feedback is taken here (another topic): the
    # latest feedback by its stamp once the rest has come, not the latest taken so far
    feedback = client.feedback(handle)
    assert len(feedback) >= 10  # every 50 ms of simulated time over >= 1 s
    last = max(feedback, key=lambda f: (f.header.stamp.sec, f.header.stamp.nanosec))
    assert abs(last.actual.positions[3] - math.radians(10.0)) < math.radians(0.5)

    # ~/query_state: the reference at a simulated time from the current reference's start
    from control_msgs.srv import QueryTrajectoryState

    query = client.probe.node.create_client(QueryTrajectoryState, "/arm_controller/query_state")
    assert query.wait_for_service(timeout_sec=30)

    def ask(sec: int):
        future = query.call_async(QueryTrajectoryState.Request(time=Time(sec=sec)))
        assert client.probe.spin_until(lambda: future.done(), 30)
        return future.result()

    later = ask(100)
    assert later.success and list(later.name) == NAMES, later.message
    assert abs(later.position[3] - math.radians(10.0)) < 1e-9 and later.velocity[3] == 0.0  # where it holds

    # ~/joint_trajectory, the trajectory controller's topic: checked as on /ddarm/joint_trajectory
    topic = client.probe.node.create_publisher(JointTrajectory, "/arm_controller/joint_trajectory", 10)
    accepted = sum("accepted trajectory" in s.message for m in status for s in m.status)
    topic.publish(goal(12.0, 1.0).trajectory)
    assert client.probe.spin_until(
        lambda: sum("accepted trajectory" in s.message for m in status for s in m.status) > accepted, 30
    )
    assert abs(ask(100).position[3] - math.radians(12.0)) < 1e-9  # the reference it took
    before = ask(0)  # (this reference began at the tick the node had, after the first goal's)
    assert not before.success and "before the current reference" in before.message

    # refused, each with its reason, the arm not moving (no reference accepted)
    accepted_before = sum("accepted goal" in s.message for m in status for s in m.status)
    bad = {
        "unknown joint names": goal(5.0, 1.0, names=[*NAMES[:5], "joint_9"]),
        "missing joints": goal(5.0, 1.0, names=["joint_4"]),
        "beyond its 180 deg/s limit": goal(60.0, 0.05),
        "NaN": goal(float("nan"), 1.0),
        "not a joint of the arm": goal(5.0, 1.0, goal_tolerance=[JointTolerance(name="joint_9", position=0.1)]),
    }
    for reason, g in bad.items():
        done = client.result(client.send(g))
        assert done.status == GoalStatus.STATUS_ABORTED and done.result.error_code == R.INVALID_GOAL
        assert reason in done.result.error_string, (reason, done.result.error_string)
    old = goal(5.0, 1.0)
    old.trajectory.header.stamp = Time(nanosec=1_000_000)  # tick 1: long past
    done = client.result(client.send(old))
    assert done.result.error_code == R.OLD_HEADER_TIMESTAMP and "the graph is at tick" in done.result.error_string
    assert sum("accepted goal" in s.message for m in status for s in m.status) == accepted_before

    # a goal tolerance the servo cannot meet, with a short goal_time: GOAL_TOLERANCE_VIOLATED
    tight = [JointTolerance(name="joint_4", position=1e-7)]
    done = client.result(
        client.send(goal(0.0, 1.0, goal_tolerance=tight, goal_time_tolerance=Duration(nanosec=20_000_000)))
    )
    assert done.result.error_code == R.GOAL_TOLERANCE_VIOLATED, done.result
    assert "joint_4 position error" in done.result.error_string

    # a path tolerance tighter than the servo's tracking: PATH_TOLERANCE_VIOLATED while it moves
    done = client.result(client.send(goal(15.0, 1.0, path_tolerance=[JointTolerance(name="joint_4", position=1e-6)])))
    assert done.result.error_code == R.PATH_TOLERANCE_VIOLATED, done.result
    # ... and the arm stops on its way and holds there (as the JTC's), not at the goal
    assert "the arm holds from tick" in done.result.error_string, done.result
    held = ask(1000)
    assert abs(held.position[3] - math.radians(15.0)) > math.radians(1.0) and held.velocity[3] == 0.0

    # a newer goal preempts the running one, which ends INVALID_GOAL; the newer one succeeds
    # (sent together, the first one 30 s long in simulated time: the newer one comes before
    # the first could end, however fast the graph runs)
    first, second = client.send_together(goal(0.0, 30.0), goal(5.0, 1.0))
    preempted, newer = client.result(first), client.result(second)
    assert preempted.result.error_code == R.INVALID_GOAL and "preempted" in preempted.result.error_string
    assert newer.result.error_code == R.SUCCESSFUL, newer.result

    # partial goals, once allowed (a live parameter, as the JTC's): the other joints hold
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    params = AsyncParameterClient(client.probe.node, "trajectory")
    assert params.wait_for_services(timeout_sec=30)
    future = params.set_parameters([Parameter("allow_partial_joints_goal", value=True)])
    assert client.probe.spin_until(lambda: future.done(), 30) and future.result().results[0].successful
    before = ask(1000)
    done = client.result(client.send(goal(8.0, 1.0, names=["joint_4"])))
    assert done.result.error_code == R.SUCCESSFUL, done.result
    after = ask(1000)
    assert abs(after.position[3] - math.radians(8.0)) < 1e-9
    assert [after.position[i] for i in (0, 1, 2, 4, 5)] == [before.position[i] for i in (0, 1, 2, 4, 5)]

    # a cancel: CANCELED, the reference brought to rest (the goal 30 s long in simulated
    # time: the cancel comes before it could end, however fast the graph runs)
    handle = client.send(goal(25.0, 30.0))
    cancel = handle.cancel_goal_async()
    assert client.probe.spin_until(lambda: cancel.done(), 30)
    done = client.result(handle)
    assert done.status == GoalStatus.STATUS_CANCELED and "holds" in done.result.error_string, done.result
    launch.stop()


def test_a_stamped_goal_gives_the_same_bits_twice(ros_domain, tmp_path):
    """Goals on simulated time: a goal stamped for a tick (its "now") starts at the same
    tick of the lockstep run however late the client sends it, so two runs with the same
    stamped goal record the same bits."""
    from control_msgs.action import FollowJointTrajectory

    tapes = []
    for k in range(2):
        directory = tmp_path / f"run{k}"
        directory.mkdir()
        launch, run, _, _, _ = launch_hold(ros_domain, directory, 24.0, "--layout", "container")
        client = Client(ros_domain)
        g = goal(15.0, 1.0)
        # a tick the graph must not have passed when the goal comes (OLD_HEADER_TIMESTAMP):
        # the container runs 10x real time and more, 20 s of simulated time leave the client
        # about 2 s of wall time from tick 0 to send it (it finds the server before tick 0)
        g.trajectory.header.stamp = Time(sec=20)
        done = client.result(client.send(g))
        assert done.result.error_code == FollowJointTrajectory.Result.SUCCESSFUL, done.result
        assert launch.wait(180) and launch.returncode == 0, launch.log()[-3000:]
        tapes.append(bag_to_tape(run / "bag"))
        client.client.destroy()
    moved = np.degrees(tapes[0].reference_position[-1, 3])
    assert abs(moved - 15.0) < 1e-9  # the goal ran
    # the action's feedback and status are in the bag, and another reader decodes them
    from rosbags.highlevel import AnyReader

    with AnyReader([tmp_path / "run1" / "run" / "bag"]) as reader:
        topics = {c.topic: c for c in reader.connections}
        feedback = [
            reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages([topics[f"{ACTION}/_action/feedback"]])
        ]
        statuses = [
            reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages([topics[f"{ACTION}/_action/status"]])
        ]
        states = [
            reader.deserialize(raw, c.msgtype)
            for c, _, raw in reader.messages([topics["/arm_controller/controller_state"]])
        ]
    assert len(feedback) >= 10 and list(feedback[-1].feedback.joint_names) == NAMES
    assert any(s.status == 4 for m in statuses for s in m.status_list)  # STATUS_SUCCEEDED
    # ~/controller_state every 20 ms of simulated time: the reference, the measured state of
    # that tick (the bag's /joint_states) and their difference
    tape = tapes[1]
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in states]
    assert len(states) > 500 and all(t % 20_000_000 == 0 for t in stamps) and stamps == sorted(set(stamps))
    for m, t in zip(states, stamps):
        k = t // 1_000_000  # the tape's row of that tick (1 ms ticks from 0)
        np.testing.assert_array_equal(m.feedback.positions, tape.position[k])
        np.testing.assert_array_equal(m.reference.positions, tape.reference_position[k])
        np.testing.assert_array_equal(m.error.positions, tape.reference_position[k] - tape.position[k])
        assert list(m.joint_names) == NAMES
    for name in TAPE_FIELDS:
        np.testing.assert_array_equal(getattr(tapes[0], name), getattr(tapes[1], name), err_msg=name)
