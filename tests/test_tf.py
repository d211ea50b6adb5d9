"""The arm for viewers: tf2_msgs built with ROS's own definition (type name and RIHS01
hash of Jazzy's package), the state publisher's transforms against Table 1's DH chain,
and its refusal of bad states."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from ddarm_control.graph.topics import subscriber_qos
from ddarm_description.kinematics import dh_frames
from ddarm_description.kinematics.urdf_tree import UrdfTree, quaternion_matrix, quaternion_xyzw
from ddarm_description.params import load_arm_params

ARM = load_arm_params()
ROOT = Path(__file__).resolve().parents[1]
#: The RIHS01 hashes a ROS 2 Jazzy install states in share/<package>/msg/<Name>.json (a
#: public table of Jazzy's hashes; std_msgs/String, built by the same wheels as ours,
#: cross-checks the table).
JAZZY_HASHES = {
    "tf2_msgs/msg/TFMessage": "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
    "std_msgs/msg/String": "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18",
}
#: ros2/geometry2, branch jazzy, tf2_msgs/msg/TFMessage.msg (read from its repository)
JAZZY_TFMESSAGE = "geometry_msgs/TransformStamped[] transforms\n"


def share_json(package: str, name: str) -> dict:
    from ament_index_python.packages import get_package_share_directory

    return json.loads((Path(get_package_share_directory(package)) / "msg" / f"{name}.json").read_text())


def test_tf2_msgs_has_ros_definition_and_the_jazzy_type_hash():
    assert (ROOT / "ros2_ws/compat/tf2_msgs/msg/TFMessage.msg").read_text() == JAZZY_TFMESSAGE
    for type_name, expected in JAZZY_HASHES.items():
        package, _, name = type_name.split("/")
        first = share_json(package, name)["type_hashes"][0]
        assert first == {"type_name": type_name, "hash_string": expected}


def test_tf2_msgs_is_built_only_where_it_is_missing():
    import subprocess
    import sys

    tool = ROOT / "ros2_ws/tools/missing_packages.py"
    out = subprocess.run([sys.executable, str(tool), "tf2_msgs", "geometry_msgs"], capture_output=True, text=True)
    assert out.stdout.split() == ["tf2_msgs"]  # the wheels have geometry_msgs, not tf2_msgs
    assert (ROOT / "ros2_ws/compat/COLCON_IGNORE").exists()  # a plain `colcon build` never finds it


def test_urdf_transforms_chain_to_table_1_dh_frames():
    """Three formulations agree: the URDF's joints (what /tf carries), chained, give Table
    1's DH frames at random configurations."""
    tree = UrdfTree.from_file()
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = rng.uniform(ARM.lower, ARM.upper)
        poses = tree.link_poses(dict(zip(ARM.joint_names, q)))
        for i, frame in enumerate(dh_frames(ARM, q)[1:], 1):
            assert np.allclose(poses[f"dh_frame_{i}"], frame, atol=1e-12, rtol=0)


def test_a_joint_s_pose_is_its_transform():
    """/tf's closed form (translation, origin quaternion times the axis rotation) against
    the 4x4 transform the tree chains: every joint of the arm, and joints of each kind
    with random origins and axes (the arm's own axes are all z), at random values."""
    from ddarm_description.kinematics.urdf_tree import UrdfJoint, rpy_matrix

    rng = np.random.default_rng(2)
    joints = list(UrdfTree.from_file().joints)
    for kind in ("revolute", "continuous", "prismatic", "fixed"):
        for _ in range(10):
            origin = np.eye(4)
            origin[:3, :3], origin[:3, 3] = rpy_matrix(*rng.uniform(-3.0, 3.0, 3)), rng.normal(size=3)
            axis = rng.normal(size=3)
            joints.append(UrdfJoint("j", kind, "a", "b", origin, axis / np.linalg.norm(axis)))
    for joint in joints:
        for q in rng.uniform(-7.0, 7.0, 20):
            tx, ty, tz, x, y, z, w = joint.pose(q)
            t = joint.transform(q)
            assert w >= 0 and abs(math.hypot(x, y, z, w) - 1) < 1e-12
            assert np.allclose([tx, ty, tz], t[:3, 3], atol=1e-12, rtol=0)
            assert np.allclose(quaternion_matrix(x, y, z, w), t[:3, :3], atol=1e-12, rtol=0)


def test_quaternions_round_trip_for_every_branch():
    from scipy.spatial.transform import Rotation

    for r in Rotation.random(200, random_state=3):
        m = r.as_matrix()
        x, y, z, w = quaternion_xyzw(m)
        assert w >= 0 and abs(math.hypot(x, y, z, w) - 1) < 1e-12
        assert np.allclose(quaternion_matrix(x, y, z, w), m, atol=1e-12)
    for m in (np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])):
        assert np.allclose(quaternion_matrix(*quaternion_xyzw(m)), m)


@pytest.mark.ros
def test_bad_states_give_no_tf_and_a_status_naming_them(ros_domain):
    from tf2_msgs.msg import TFMessage

    ros_domain.start("ddarm_sim", "state_publisher", params={"period_ticks": 1})
    probe = ros_domain.probe
    tf = probe.subscribe(TFMessage, "/tf")
    status = probe.subscribe(DiagnosticArray, "/ddarm/state_publisher/status")
    description = probe.collect(String, "/robot_description", 1, 60, qos=subscriber_qos("/robot_description"))
    assert "<robot" in description[0].data
    static = probe.collect(TFMessage, "/tf_static", 1, 60, qos=subscriber_qos("/tf_static"))
    assert {t.child_frame_id for t in static[0].transforms} == {f"dh_frame_{i}" for i in range(1, 7)}
    pub = probe.node.create_publisher(JointState, "/joint_states", 10)
    assert probe.wait_for_subscribers(pub, 1, 30)
    names = list(ARM.joint_names)

    def state(sec: int, names=names, position=None) -> JointState:
        msg = JointState(name=names, position=position if position is not None else [0.1] * len(names))
        msg.header.stamp.sec = sec
        return msg

    bad = [
        (1, state(1, position=[0.1, float("nan"), 0, 0, 0, 0]), "non-finite position of ['joint_2']"),
        (2, state(2, names=names[:5], position=[0.0] * 5), "no position for ['joint_6']"),
        (3, state(3, position=[0.0] * 4), "6 names but 4 positions"),
    ]
    texts = lambda: [s.message for m in status for s in m.status]  # noqa: E731
    named = lambda: sum(any(r in t for t in texts()) for _, _, r in bad) == 3  # noqa: E731
    for _ in range(3):  # best effort: again if one was lost (the status names 10)
        for _, msg, _ in bad:
            pub.publish(msg)
        if probe.spin_until(named, 5):
            break
    assert named(), texts()
    for _ in range(50):  # a good one after them: the node runs on
        pub.publish(state(4))
        if probe.spin_until(lambda: any(m.transforms[0].header.stamp.sec == 4 for m in tf), 0.5):
            break
    assert any(m.transforms[0].header.stamp.sec == 4 for m in tf)
    assert {m.transforms[0].header.stamp.sec for m in tf} == {4}


def test_a_recorded_run_s_tf_waits_for_the_recorder_s_status_not_for_any_subscriber(ros_domain):
    """With wait_for_recorder, a re-sent state's /tf goes out again until the recorder's
    latched status says it is recording: a viewer on /tf before the recorder (RViz2, ``ros2
    topic echo``) must not make the state publisher drop tick 0's /tf for a recorder that
    matches later (the plant holds tick 0, re-sending it, until the recorder has every
    topic); once the recorder is recording, a re-send gives no /tf, the next tick does."""
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
    from tf2_msgs.msg import TFMessage

    from ddarm_control.graph import announce
    from ddarm_control.graph.topics import latched_qos, status_topic

    ros_domain.start("ddarm_sim", "state_publisher", params={"period_ticks": 20, "wait_for_recorder": True})
    probe = ros_domain.probe
    viewer = probe.subscribe(TFMessage, "/tf")
    pub = probe.node.create_publisher(JointState, "/joint_states", 10)
    assert probe.wait_for_subscribers(pub, 1, 60)

    def state(nanosec: int) -> JointState:
        msg = JointState(name=list(ARM.joint_names), position=[0.1] * 6)
        msg.header.stamp.nanosec = nanosec
        return msg

    def at(received: list, nanosec: int) -> int:
        return sum(m.transforms[0].header.stamp.nanosec == nanosec for m in received)

    def send_until(msg: JointState, done) -> bool:
        for _ in range(100):  # best effort: again until it is through
            pub.publish(msg)
            if probe.spin_until(done, 0.3):
                return True
        return False

    assert send_until(state(0), lambda: at(viewer, 0) > 0)  # tick 0: the viewer has it
    late = probe.subscribe(TFMessage, "/tf")  # the recorder, matched after
    assert probe.wait_for_publishers("/tf", 1, 60)
    assert send_until(state(0), lambda: at(late, 0) > 0), "a re-sent tick 0 gave the late recorder no /tf"
    recording = probe.node.create_publisher(DiagnosticArray, status_topic("recorder"), latched_qos())
    recording.publish(
        DiagnosticArray(
            status=[
                DiagnosticStatus(
                    message=f"{announce.RECORDING}: every ready topic delivers",
                    values=[KeyValue(key=k, value=v) for k, v in announce.event_values(announce.RECORDING).items()],
                )
            ]
        )
    )
    # the status reaches the node some time after it matches; until then a re-send still
    # gives /tf. Then three re-sends in a row give none (a lost one would be one), and
    # tick 20 does
    silent = 0
    for _ in range(200):
        before = at(late, 0)
        pub.publish(state(0))
        probe.spin_for(0.3)
        silent = silent + 1 if at(late, 0) == before else 0
        if silent == 3:
            break
    assert silent == 3, "re-sends of tick 0 still give /tf after the recorder's status"
    assert send_until(state(20_000_000), lambda: at(late, 20_000_000) > 0)


@pytest.mark.ros
def test_a_state_publisher_held_up_still_gives_every_period_s_tf(ros_domain):
    """The state publisher is not in the lockstep: the graph runs on while the scheduler
    holds it up, and a state that leaves its queue untaken is a /tf that never goes out.
    Stopped (SIGSTOP) while 800 ticks' states arrive and then continued, it gives the /tf
    of every 20th of them."""
    import os
    import signal

    from tf2_msgs.msg import TFMessage

    from ddarm_control.graph.topics import tf_qos, tick_qos

    node = ros_domain.start("ddarm_sim", "state_publisher", params={"period_ticks": 20})
    probe = ros_domain.probe
    tf = probe.subscribe(TFMessage, "/tf", tf_qos())
    pub = probe.node.create_publisher(JointState, "/joint_states", tick_qos())
    assert probe.wait_for_subscribers(pub, 1, 60) and probe.wait_for_publishers("/tf", 1, 60)
    ticks = lambda: {m.transforms[0].header.stamp.nanosec // 1_000_000 for m in tf}  # noqa: E731

    def state(tick: int) -> JointState:  # 1 kHz: tick k at k ms
        msg = JointState(name=list(ARM.joint_names), position=[0.1] * 6)
        msg.header.stamp.nanosec = tick * 1_000_000
        return msg

    for _ in range(100):  # tick 0 until its /tf comes: both ends have matched
        pub.publish(state(0))
        if probe.spin_until(lambda: 0 in ticks(), 0.3):
            break
    assert ticks() == {0}
    os.kill(node.pid, signal.SIGSTOP)
    try:
        for tick in range(1, 801):
            pub.publish(state(tick))
    finally:
        os.kill(node.pid, signal.SIGCONT)
    expected = set(range(0, 801, 20))
    probe.spin_until(lambda: ticks() >= expected, 30)
    assert ticks() == expected, sorted(expected - ticks())
