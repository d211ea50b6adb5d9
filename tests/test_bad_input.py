"""Bad input, table-driven: each row sends one bad message from this process to a
running node, and asserts that the node refuses it with a clear status message (and
log line), does not apply it, and goes on working with the next good message.

To add a case, add one line to CASES: (node, topic, message factory, reason text).
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ddarm_control.graph import conversions as cconv
from ddarm_control.graph.topics import command_topic, event_qos, latched_qos, status_topic, tick_qos
from ddarm_control.trajectories.reference import Sampled
from ddarm_msgs.msg import Disturbance, FeedforwardTorque, JointCommand, SampledTrajectory
from ddarm_sim.nodes.conversions import stamp
from ddarm_sim.testing import RosDomain

pytestmark = pytest.mark.ros
NAMES = [f"joint_{i}" for i in range(1, 7)]


def command(joint="joint_1", tick=0, voltage=0.0, stamp_tick=None):
    return JointCommand(
        header=Header(stamp=stamp(tick if stamp_tick is None else stamp_tick, 1_000_000)),
        joint_name=joint,
        tick=tick,
        voltage=voltage,
    )


def joint_trajectory(names=NAMES, times=(0.5, 1.0), positions=None, velocities=None, accelerations=None):
    msg = JointTrajectory(joint_names=list(names))
    positions = positions if positions is not None else [[0.0] * len(names), [0.05] * len(names)]
    for k, t in enumerate(times):
        p = JointTrajectoryPoint(
            positions=list(positions[k]), time_from_start=Duration(sec=int(t), nanosec=int((t % 1) * 1e9))
        )
        if velocities is not None:
            p.velocities = list(velocities[k])
        if accelerations is not None:
            p.accelerations = list(accelerations[k])
        msg.points.append(p)
    return msg


def joint_state(names=NAMES, position=None, tick=0):
    return JointState(
        header=Header(stamp=stamp(tick, 1_000_000)),
        name=list(names),
        position=list(position if position is not None else [0.0] * len(names)),
        velocity=[0.0] * len(names),
        effort=[0.0] * len(names),
    )


def sampled(n=10, bad=None):
    s = Sampled(0, 1e-3, np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, 6)))
    msg = cconv.sampled_to_msg(s, NAMES, 7)
    if bad == "nan":
        msg.position[3] = math.nan
    elif bad == "length":
        msg.num_samples = n + 1
    elif bad == "end":
        msg.end_tick = n - 2  # the reference would end inside this window
    return msg


def feedforward_msg(bad="nan"):
    s = Sampled(0, 1e-3, np.zeros((10, 6)), np.zeros((10, 6)), np.zeros((10, 6)))
    msg = cconv.feedforward_to_msg(np.zeros((10, 6)), s, NAMES, 7, "full", True)
    msg.torque[5] = math.inf
    return msg


@functools.lru_cache(maxsize=1)
def huge_trajectory(n: int = 10**6) -> JointTrajectory:
    """n points 1 ms apart (the same point object n times: built in a second)."""
    msg = JointTrajectory(joint_names=list(NAMES))
    point = JointTrajectoryPoint(positions=[0.0] * 6, time_from_start=Duration(sec=1))
    msg.points = [point] * n
    return msg


far = math.radians(95.0)
CASES = [
    # node         topic                         factory                                                     reason
    ("plant", command_topic("joint_1"), lambda: command(voltage=math.nan), "not_finite"),
    ("plant", command_topic("joint_1"), lambda: command(voltage=math.inf), "not_finite"),
    # refused commands carry a voltage (7 V) that would show in the next state if applied
    ("plant", command_topic("joint_2"), lambda: command(joint="joint_1", voltage=7.0), "wrong_joint"),
    ("plant", command_topic("joint_1"), lambda: command(tick=5, voltage=7.0), "future"),
    ("plant", command_topic("joint_1"), lambda: command(tick=0, stamp_tick=3, voltage=7.0), "bad_stamp"),
    ("plant", "/ddarm/disturbance", lambda: Disturbance(frame="dh_frame_6", force=[math.nan, 0.0, 0.0]), "NaN"),
    ("plant", "/ddarm/disturbance", lambda: Disturbance(joint_torque=[1.0, 2.0]), "joint_torque has 2 values"),
    ("plant", "/ddarm/disturbance", lambda: Disturbance(frame="no_such_link", force=[1.0, 0.0, 0.0]), "no_such_link"),
    ("servo", "/joint_states", lambda: joint_state(position=[0, 0, 0, math.nan, 0, 0]), "non-finite"),
    ("servo", "/joint_states", lambda: joint_state(names=NAMES[:3], position=[0.0] * 3), "no joint_4"),
    ("servo", "/ddarm/reference", lambda: sampled(bad="nan"), "NaN or infinite"),
    ("servo", "/ddarm/reference", lambda: sampled(bad="length"), "expected num_samples"),
    ("servo", "/ddarm/reference", lambda: sampled(bad="end"), "end_tick 8 before the window's last tick 9"),
    ("servo", "/ddarm/feedforward", feedforward_msg, "NaN or infinite"),
    (
        "trajectory",
        "/ddarm/joint_trajectory",
        lambda: joint_trajectory(positions=[[0.0] * 6, [0, math.nan, 0, 0, 0, 0]]),
        "NaN or infinite",
    ),
    ("trajectory", "/ddarm/joint_trajectory", lambda: joint_trajectory(times=(1.0, 1.0)), "not strictly increasing"),
    (
        "trajectory",
        "/ddarm/joint_trajectory",
        lambda: joint_trajectory(positions=[[0.0] * 6, [0, far, 0, 0, 0, 0]]),
        "outside",
    ),
    (
        "trajectory",
        "/ddarm/joint_trajectory",
        lambda: joint_trajectory(velocities=[[0.0] * 6, [0, 0, 0, 4.0, 0, 0]]),
        "beyond the 180 deg/s limit",
    ),
    (
        "trajectory",
        "/ddarm/joint_trajectory",
        lambda: joint_trajectory(velocities=[[0.0] * 6] * 2, accelerations=[[0.0] * 6, [0, 0, 0, 0, 0, 5000.0]]),
        "peak torque",
    ),
    (
        "trajectory",
        "/ddarm/joint_trajectory",
        lambda: joint_trajectory(accelerations=[[0.0] * 6] * 2),
        "accelerations without velocities",
    ),
    # positions only, 60 deg in 0.05 s: checked after interpolation, the peak named with its time
    (
        "trajectory",
        "/ddarm/joint_trajectory",
        lambda: joint_trajectory(times=(0.05,), positions=[[0, 0, 0, math.radians(60), 0, 0]]),
        "joint_4 speed peaks at",
    ),
    ("trajectory", "/ddarm/joint_trajectory", lambda: joint_trajectory(times=(), positions=[]), "empty trajectory"),
    (
        "trajectory",
        "/ddarm/joint_trajectory",
        lambda: joint_trajectory(names=NAMES[:5], positions=[[0.0] * 5, [0.0] * 5]),
        "missing joints",
    ),
    (
        "trajectory",
        "/ddarm/joint_trajectory",
        lambda: joint_trajectory(names=NAMES[:5] + ["elbow"]),
        "unknown joint names",
    ),
    (
        "trajectory",
        "/ddarm/joint_trajectory",
        lambda: joint_trajectory(names=NAMES[:5] + ["joint_5"]),
        "duplicated joint names",
    ),
    (
        "trajectory",
        "/ddarm/joint_trajectory",
        lambda: joint_trajectory(positions=[[0.0] * 6, [0.0] * 5]),
        "every point needs 6 values",
    ),
    ("trajectory", "/ddarm/joint_trajectory", huge_trajectory, "more than the 100000 accepted"),
]
TYPES = {
    "/ddarm/disturbance": (Disturbance, event_qos),
    "/joint_states": (JointState, tick_qos),
    "/ddarm/reference": (SampledTrajectory, latched_qos),
    "/ddarm/feedforward": (FeedforwardTorque, latched_qos),
    "/ddarm/joint_trajectory": (JointTrajectory, event_qos),
}
STATUS = {"plant": "plant", "servo": "servo_joint_4", "trajectory": "trajectory"}


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    """One plant, one servo (joint_4) and one trajectory node, with no controllers
    attached to the plant: lockstep holds tick 0 until this test sends commands."""
    domain = RosDomain(tmp_path_factory.mktemp("bad_input"))
    # no servo for joints 1-3, 5, 6: the start-up timeout must outlast the module's tests
    plant = domain.start("ddarm_sim", "plant", params={"fault_timeout_s": 60.0, "startup_timeout_s": 600.0})
    servo = domain.start(
        "ddarm_control",
        "servo",
        node_name="servo_joint_4",
        params={"joint": "joint_4", "require_feedforward": False},
        args=["--ros-args", "-r", "__node:=servo_joint_4"],
        name="servo",
    )
    traj = domain.start("ddarm_control", "trajectory")
    for proc, text in ((plant, "plant ready"), (servo, "ready"), (traj, "trajectory ready")):
        assert proc.wait_for_output(text, timeout=120), proc.log()
    status = {
        node: domain.probe.subscribe(DiagnosticArray, status_topic(name), event_qos()) for node, name in STATUS.items()
    }
    pubs = {}
    try:
        yield domain, status, pubs, {"plant": plant, "servo": servo, "trajectory": traj}
    finally:
        domain.close()


def _publisher(domain, pubs, topic):
    if topic not in pubs:
        msg_type, qos = TYPES.get(topic, (JointCommand, tick_qos))
        pubs[topic] = domain.probe.node.create_publisher(msg_type, topic, qos())
        domain.probe.wait_for_subscribers(pubs[topic], 1, timeout=30)
    return pubs[topic]


@pytest.mark.parametrize("node,topic,factory,reason", CASES, ids=[f"{c[0]}:{c[3]}" for c in CASES])
def test_bad_message_is_refused_with_a_reason(graph, node, topic, factory, reason):
    domain, status, pubs, procs = graph
    pub = _publisher(domain, pubs, topic)
    before = len(status[node])
    seen = False
    for _ in range(20):  # re-send: a new writer may be seen by the node a moment after it sees us
        pub.publish(factory())
        seen = domain.probe.spin_until(
            lambda: any(reason in st.message for arr in status[node][before:] for st in arr.status), 1.5
        )
        if seen:
            break
    assert seen, f"no status naming {reason!r}: {[s.message for a in status[node][before:] for s in a.status]}"
    assert procs[node].alive()


def test_a_burst_of_10k_commands_is_refused_without_flooding(graph):
    """10^4 commands for a future tick, as fast as this process publishes them (about a
    second here; the limit is a count, not a rate, so no timing is asserted): none
    applied, the log and the status stay short (the first 10 of a kind, then every
    1000th), the plant goes on (the next test advances it with good commands)."""
    domain, status, pubs, procs = graph
    pub = _publisher(domain, pubs, command_topic("joint_3"))
    before = len(status["plant"])
    msgs = [command(joint="joint_3", tick=7) for _ in range(10_000)]
    for msg in msgs:
        pub.publish(msg)
    domain.probe.spin_for(2.0)
    refused = [s.message for a in status["plant"][before:] for s in a.status if "refused command (future" in s.message]
    assert refused and len(refused) <= 20, refused
    assert procs["plant"].alive()


def test_nodes_go_on_working_after_bad_input(graph):
    """After every refused message, good commands for tick 0 advance the plant, and its
    state at tick 1 is exactly Plant.step with the accepted voltages alone (no refused
    command, NaN or disturbance in it): the same step computed in this process."""
    from ddarm_description.params import load_arm_params
    from ddarm_msgs.msg import ArmState, DriveState
    from ddarm_sim.plant.plant import Plant, PlantConfig

    domain, status, pubs, procs = graph
    states = domain.probe.subscribe(JointState, "/joint_states", tick_qos())
    truth = domain.probe.subscribe(ArmState, "/ddarm/ground_truth", tick_qos())
    drive = domain.probe.subscribe(DriveState, "/ddarm/drive_state", tick_qos())
    at_tick_1 = lambda msgs: [m for m in msgs if m.header.stamp.nanosec == 1_000_000]  # noqa: E731
    advanced = False
    for _ in range(20):  # good commands for tick 0 advance the plant
        for j in NAMES:
            _publisher(domain, pubs, command_topic(j)).publish(command(joint=j, tick=0))
        advanced = domain.probe.spin_until(lambda: at_tick_1(states) and at_tick_1(truth) and at_tick_1(drive), 1.5)
        if advanced:
            break
    assert advanced, "plant did not advance"
    applied = np.array(at_tick_1(drive)[0].voltage)
    assert np.all(np.isfinite(applied)) and not np.any(applied == 7.0), applied
    assert np.array_equal(np.delete(applied, 3), np.zeros(5))  # joint 4: its servo's answer
    twin = Plant(load_arm_params(), PlantConfig(), np.zeros(6)).step(applied)
    state = at_tick_1(truth)[0]
    assert np.array_equal(np.array(state.position), twin.true_position)
    assert np.array_equal(np.array(state.velocity), twin.true_velocity)
    before = len(status["trajectory"])
    _publisher(domain, pubs, "/ddarm/joint_trajectory").publish(joint_trajectory())
    assert domain.probe.spin_until(
        lambda: any("accepted trajectory" in st.message for a in status["trajectory"][before:] for st in a.status), 30
    )
    assert all(p.alive() for p in procs.values())


@pytest.mark.parametrize(
    "name,value,reason",
    [
        ("resend_timeout_s", -1.0, "out of range"),
        ("fault_timeout_s", "soon", ""),
        ("control_rate_hz", 500.0, "read-only"),
    ],
)
def test_bad_parameter_update_is_refused_with_a_reason(graph, name, value, reason):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    domain = graph[0]
    client = domain.probe.node.create_client(SetParameters, "/plant/set_parameters")
    assert domain.probe.spin_until(lambda: client.service_is_ready(), 30)
    future = client.call_async(SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()]))
    assert domain.probe.spin_until(lambda: future.done(), 30)
    result = future.result().results[0]
    assert not result.successful
    assert reason.lower() in result.reason.lower() or not reason


def test_a_refused_reference_leaves_the_servo_on_the_previous_one(ros_domain):
    """A servo given a good reference, then a NaN one, answers the next states exactly as
    the in-process law does with the good reference alone (the refused one had no effect)."""
    from ddarm_control.controller import ControllerSpec, servo_config
    from ddarm_control.joint_servo import JointServo
    from ddarm_control.servo import ServoLaw
    from ddarm_description.params import load_arm_params

    servo = ros_domain.start("ddarm_control", "servo", params={"joint": "joint_4", "require_feedforward": False})
    assert servo.wait_for_output("ready", 120), servo.log()
    probe = ros_domain.probe
    commands = probe.subscribe(JointCommand, command_topic("joint_4"), tick_qos())
    status = probe.subscribe(DiagnosticArray, status_topic("servo"), event_qos())
    refs = probe.node.create_publisher(SampledTrajectory, "/ddarm/reference", latched_qos())
    states = probe.node.create_publisher(JointState, "/joint_states", tick_qos())
    assert probe.wait_for_subscribers(refs, 1, 30) and probe.wait_for_subscribers(states, 1, 30)
    good = Sampled(0, 1e-3, np.full((10, 6), 0.1), np.zeros((10, 6)), np.zeros((10, 6)))
    law = JointServo(
        ServoLaw(servo_config(load_arm_params(), ControllerSpec(), "joint_4", np.zeros(6))),
        1e-3,
        require_feedforward=False,
    )
    law.set_reference(good.joint(3), 1)
    readings = [(0.0, 0.0), (0.001, 0.02), (0.003, 0.05), (0.006, 0.04)]

    def answered(k: int) -> JointCommand:
        q, v = readings[k]
        msg = joint_state(position=[0, 0, 0, q, 0, 0], tick=k)
        msg.velocity = [0, 0, 0, v, 0, 0]
        for _ in range(50):  # best effort: again until this tick is answered
            states.publish(msg)
            if probe.spin_until(lambda: any(c.tick == k for c in commands), 0.2):
                break
        return next(c for c in commands if c.tick == k)

    refs.publish(cconv.sampled_to_msg(good, NAMES, 1))
    # the latched topic keeps one message: the good one must have arrived before the bad one
    first = answered(0)
    refs.publish(sampled(bad="nan"))
    assert probe.spin_until(lambda: any("NaN or infinite" in s.message for m in status for s in m.status), 30)
    for k in range(len(readings)):
        got = first if k == 0 else answered(k)
        expected = law.answer(k, *readings[k])
        assert got.voltage == expected.voltage and got.reference_id == 1, (k, got.voltage, expected.voltage)


def test_composed_servos_refuse_one_joints_bad_reading_and_answer_the_others(ros_domain):
    """The composed servos answer a state for all their joints in one compiled call
    (``composed_answers``), the state as the plant writes its bytes: a reading that is not
    finite is refused by its joint's node alone, on its status, while the other joint
    answers that tick; both answer the next one; every voltage the in-process law's."""
    from ddarm_control.controller import ControllerSpec, servo_config
    from ddarm_control.joint_servo import JointServo
    from ddarm_control.messages.cdr import JointStateCdr
    from ddarm_control.servo import ServoLaw
    from ddarm_description.params import load_arm_params

    servos = ros_domain.start(
        "ddarm_control", "servos", params={"joints": ["joint_3", "joint_4"], "require_feedforward": False}
    )
    assert servos.wait_for_output("composed in one process", 120), servos.log()
    probe = ros_domain.probe
    commands = {j: probe.subscribe(JointCommand, command_topic(j), tick_qos()) for j in ("joint_3", "joint_4")}
    status = probe.subscribe(DiagnosticArray, status_topic("servo_joint_4"), event_qos())
    refs = probe.node.create_publisher(SampledTrajectory, "/ddarm/reference", latched_qos())
    states = probe.node.create_publisher(JointState, "/joint_states", tick_qos())
    assert probe.wait_for_subscribers(refs, 1, 30) and probe.wait_for_subscribers(states, 1, 30)
    good = Sampled(0, 1e-3, np.full((10, 6), 0.1), np.zeros((10, 6)), np.zeros((10, 6)))
    laws = {
        j: JointServo(ServoLaw(servo_config(load_arm_params(), ControllerSpec(), j, np.zeros(6))), 1e-3, False)
        for j in ("joint_3", "joint_4")
    }
    for i, law in enumerate(laws.values()):
        law.set_reference(good.joint(2 + i), 1)
    refs.publish(cconv.sampled_to_msg(good, NAMES, 1))
    writer = JointStateCdr(NAMES)  # the plant's bytes: what the composed servos answer together
    readings = {0: (0.01, 0.02), 1: (0.02, math.nan), 2: (0.03, 0.05)}

    def send(k: int, answered_by: tuple[str, ...]) -> None:
        q, v = readings[k]
        position, velocity = np.full(6, q), np.full(6, 0.01)
        velocity[3] = v  # joint_4's
        data = writer.encode(0, k * 1_000_000, position, velocity, np.zeros(6))
        for _ in range(50):  # best effort: again until this tick is answered
            states.publish(data)
            if probe.spin_until(lambda: all(any(c.tick == k for c in commands[j]) for j in answered_by), 0.2):
                return
        raise AssertionError(f"tick {k} not answered by {answered_by}")

    send(0, ("joint_3", "joint_4"))
    send(1, ("joint_3",))
    assert probe.spin_until(lambda: any("non-finite" in s.message for m in status for s in m.status), 30)
    send(2, ("joint_3", "joint_4"))
    for j, law in laws.items():
        for k, (q, v) in readings.items():
            got = [c for c in commands[j] if c.tick == k]
            if j == "joint_4" and k == 1:
                assert not got  # refused, never answered
                continue
            expected = law.answer(k, q, v if j == "joint_4" else 0.01)
            assert got and got[0].voltage == expected.voltage, (j, k, got, expected)
    assert servos.alive()
