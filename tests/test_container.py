"""The container layout (``ddarm launch --layout container``): every node in one process,
messages handed over without DDS, DDS only for subscribers in other processes."""

from __future__ import annotations

import sys
import time

import pytest
from sensor_msgs.msg import JointState

from ddarm_control.graph.topics import latched_qos, tick_qos
from ddarm_msgs.msg import SampledTrajectory
from ddarm_sim.recording.bag import read_messages
from ddarm_sim.runs.launch import Launcher
from ddarm_sim.runs.scenario import find_scenario
from ddarm_sim.testing import SAME_BITS, TAPE_FIELDS, assert_same_bits, scenario_variant

pytestmark = pytest.mark.ros


def test_a_container_run_is_one_process_bit_identical_to_simulate_with_every_tick_recorded(tmp_path):
    """Fig. 13's two-joint run with full feedforward: plant, six servos, feedforward,
    trajectory, state publisher and recorder in one process."""
    path = find_scenario("two_joints_4_6_full")
    result = Launcher(path, tmp_path / "run", layout="container", quiet=True, node_params=SAME_BITS).run()
    assert result.exit_code == 0
    assert set(result.cpu_s) == {"container"}  # one process
    assert result.coverage is not None and result.coverage.complete, result.coverage
    assert_same_bits(result.bag, path, (*TAPE_FIELDS, "feedforward"))
    log = (tmp_path / "run" / "logs" / "container.log").read_text()
    assert "[plant]: finished at tick" in log and "[recorder]: recorder closed" in log


def test_a_subscriber_in_another_process_gets_the_container_s_topics(ros_domain, tmp_path):
    """The test process is the other process: it hears /joint_states (best effort, per
    tick) and the latched reference through DDS, with the values the bag holds."""
    # long enough to outlast discovery (this process announces itself every 3 s, env.sh's
    # profile): the plant does not wait for subscribers it does not know
    path = scenario_variant(tmp_path, "step_joint_4", "longer", duration_s=5.0)
    # a queue deeper than the run's 5001 states: the probe takes them as it spins, behind a
    # container at 5x real time on a loaded machine, and a shallower queue drops what it has
    # not taken yet (depth 10 lost 60 % of them, depth 1000 once every state of three tenths
    # of the run: a test of this process's speed, not of the container's delivery)
    states = ros_domain.probe.subscribe(JointState, "/joint_states", tick_qos(depth=6000))
    references = ros_domain.probe.subscribe(SampledTrajectory, "/ddarm/reference", latched_qos())
    run_dir = tmp_path / "run"
    launch = ros_domain.start_argv(
        [
            sys.executable,
            "-m",
            "ddarm_sim.cli",
            "launch",
            str(path),
            "--layout",
            "container",
            "--run-dir",
            str(run_dir),
            "--domain-id",
            str(ros_domain.domain_id),
            "--quiet",
        ],
        "launch",
    )
    assert ros_domain.probe.spin_until(lambda: not launch.alive(), 240), launch.log()
    ros_domain.probe.spin_for(0.5)
    assert launch.returncode == 0, launch.log()
    assert len(references) == 1 and references[0].num_samples == 5001
    bag = {
        m.header.stamp.sec * 10**9 + m.header.stamp.nanosec: list(m.position)
        for _, _, m in read_messages(run_dir / "bag", {"/joint_states"})
    }
    heard = {m.header.stamp.sec * 10**9 + m.header.stamp.nanosec: list(m.position) for m in states}
    assert heard, "no /joint_states heard outside the container"
    assert all(bag[stamp] == position for stamp, position in heard.items())
    # from the first state heard on, states heard all through the run (not all of them:
    # best effort over UDP may lose some, and how many says how fast this process is)
    after_first = sorted(stamp for stamp in bag if stamp >= min(heard))
    tenths = [after_first[k * len(after_first) // 10 : (k + 1) * len(after_first) // 10] for k in range(10)]
    assert all(heard.keys() & set(tenth) for tenth in tenths), [len(heard.keys() & set(t)) for t in tenths]


def test_a_container_stopped_while_it_builds_its_nodes_closes_its_bag(ros_domain, tmp_path):
    """SIGTERM as soon as the servos exist (before the plant): the nodes built so far are
    destroyed, the recorder's bag is closed (metadata.yaml), exit status 0."""
    import signal

    proc = ros_domain.start("ddarm_sim", "container", params={"output": str(tmp_path / "bag")})
    assert proc.wait_for_output("composed in one process", timeout=120), proc.log()
    proc.signal(signal.SIGTERM)
    proc.proc.wait(timeout=30)
    assert proc.proc.returncode == 0, proc.log()
    assert (tmp_path / "bag" / "metadata.yaml").is_file(), proc.log()


def test_intra_process_delivery_rules(ros_domain):
    """ddarm_control.graph.intra_process on two nodes of this process: a topic published
    here is delivered here, in publish order, never inside publish, latched history to a
    later subscriber, converted once for a subscriber that asked for the other form (bytes,
    an object), as published for a per-tick reader, and counted as a subscriber; a topic
    nobody here publishes is a DDS subscription."""
    import rclpy
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    from ddarm_control.graph.intra_process import GraphNode, IntraProcess, LocalSubscription, install

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain.domain_id)
    bus = IntraProcess()
    install(bus)
    try:
        a, b = GraphNode("a", context=context), GraphNode("b", context=context)
        got, raw = [], []
        pub = a.create_publisher(String, "/t", tick_qos())
        latched = a.create_publisher(String, "/latched", latched_qos())
        latched.publish(String(data="kept"))  # before anyone subscribes
        b.create_subscription(String, "/t", lambda m: got.append(m.data), tick_qos())
        b.create_subscription(String, "/t", lambda d, info: raw.append(d), tick_qos(), raw=True)
        outside = b.create_subscription(String, "/elsewhere", lambda m: None, tick_qos())
        bus.connect()
        late = b.create_subscription(String, "/latched", lambda m: got.append(m.data), latched_qos())
        assert isinstance(late, LocalSubscription) and late.local
        assert outside.dds is not None and not outside.local  # nobody here publishes it
        assert pub.get_subscription_count() == 2  # the two local ones
        for text in ("one", "two"):
            pub.publish(String(data=text))
        assert got == [] and raw == []  # not inside publish
        assert not bus.drain(1.0)
        assert got == ["kept", "one", "two"]
        assert raw == [serialize_message(String(data="one")), serialize_message(String(data="two"))]
        # bytes published (the plant's and servos' per-tick messages): a raw subscriber gets
        # them as they are, an ordinary one the object (deserialized once), a per-tick reader
        # whatever was published; from outside the process it is an ordinary DDS subscription
        either = []
        b.create_tick_subscription(String, "/t", either.append, tick_qos())
        foreign = b.create_tick_subscription(String, "/elsewhere", either.append, tick_qos())
        assert foreign.dds is not None and not foreign.local and not foreign.raw
        data = serialize_message(String(data="three"))
        pub.publish(data)
        pub.publish(String(data="four"))
        assert not bus.drain(1.0)
        assert got[-2:] == ["three", "four"] and raw[-2] is data
        assert either[0] is data and either[1].data == "four"
    finally:
        install(None)
        rclpy.try_shutdown(context=context)


def test_a_polled_subscription_takes_what_dds_holds_at_each_poll_and_no_more(ros_domain):
    """``GraphNode.create_polled_subscription`` (the trajectory node's /clock): no message
    is taken until the node's timer polls; a poll takes what DDS holds, in order (with a
    depth-1 QoS: the latest message only); the hidden node it uses is not renamed by a
    process-wide ``__node`` remap; in a container it is an ordinary subscription."""
    import rclpy
    from builtin_interfaces.msg import Time
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile
    from rclpy.serialization import deserialize_message
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    from ddarm_control.graph.intra_process import GraphNode, IntraProcess, LocalSubscription, install
    from ddarm_control.graph.topics import clock_qos

    context = rclpy.Context()
    rclpy.init(args=["--ros-args", "-r", "__node:=renamed"], context=context, domain_id=ros_domain.domain_id)
    try:
        node = GraphNode("polling", context=context)
        assert node.get_name() == "renamed"
        clocks, texts = [], []
        reliable = QoSProfile(depth=10)
        node.create_polled_subscription(String, "/texts", lambda d, info: texts.append(d), reliable, 3600.0, raw=True)
        polled = node.create_polled_subscription(
            Clock, "/clock", lambda m, info: clocks.append(m.clock.sec), clock_qos(), 3600.0
        )
        assert node._poll_node.get_name() == "_renamed_poll"
        talker = rclpy.create_node("talker", context=context)
        clock_pub = talker.create_publisher(Clock, "/clock", clock_qos())
        text_pub = talker.create_publisher(String, "/texts", reliable)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + 60
        while not (clock_pub.get_subscription_count() and text_pub.get_subscription_count()):
            assert time.monotonic() < deadline, "no match"
            time.sleep(0.05)
        for sec in range(1, 6):
            clock_pub.publish(Clock(clock=Time(sec=sec)))
            text_pub.publish(String(data=f"t{sec}"))
        executor.spin_once(timeout_sec=0.5)  # its timer is an hour away
        assert clocks == [] and texts == []
        per_poll = []
        while 5 not in clocks or len(texts) < 5:  # DDS delivers asynchronously
            assert time.monotonic() < deadline, (clocks, texts)
            before = len(clocks)
            for sub in node._poll_timers[3600.0]:  # what the timer does
                sub.poll()
            per_poll.append(len(clocks) - before)
            time.sleep(0.02)
        assert max(per_poll) == 1 and clocks == sorted(set(clocks))  # depth 1: the latest at each poll
        assert [deserialize_message(d, String).data for d in texts] == [f"t{k}" for k in range(1, 6)]
        assert polled.subscription.handle.take_message(Clock, False) is None  # nothing left behind
        node.destroy_node()
        install(IntraProcess())
        inside = GraphNode("inside", context=context).create_polled_subscription(
            Clock, "/clock", lambda m, info=None: None, clock_qos(), 0.02
        )
        assert isinstance(inside, LocalSubscription)
    finally:
        install(None)
        rclpy.try_shutdown(context=context)


def test_a_tick_subscription_taken_when_asked_waits_for_its_node_in_order_with_dds_s_time(ros_domain):
    """``create_tick_subscription(..., when_asked=True)`` (the realtime plant's commands):
    what DDS brings waits until the node's ``take_pending``, then comes raw, in order, with
    the time DDS received it; in a container, a publisher in the process still hands its
    messages over as it publishes them, and only a topic from outside waits."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import String

    from ddarm_control.graph.intra_process import GraphNode, IntraProcess, install
    from ddarm_control.graph.run import PolledSubscription

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain.domain_id)
    try:
        node = GraphNode("asking", context=context)
        got = []
        node.create_tick_subscription(String, "/asked", lambda d, info=None: got.append((d, info)), 10, when_asked=True)
        talker = rclpy.create_node("talker", context=context)
        pub = talker.create_publisher(String, "/asked", QoSProfile(depth=10))
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + 60
        while not pub.get_subscription_count():
            assert time.monotonic() < deadline, "no match"
            time.sleep(0.05)
        sent_at = time.time_ns()
        for k in range(3):
            pub.publish(String(data=f"m{k}"))
        executor.spin_once(timeout_sec=0.3)
        assert got == []  # no wake-up, nothing taken
        while len(got) < 3:  # DDS delivers asynchronously
            assert time.monotonic() < deadline, got
            node.take_pending()
            time.sleep(0.02)
        assert [deserialize_message(d, String).data for d, _ in got] == ["m0", "m1", "m2"]
        assert all(sent_at <= info["received_timestamp"] <= time.time_ns() for _, info in got)
        node.destroy_node()

        bus = IntraProcess()
        install(bus)
        inside, outside = [], []
        publisher = GraphNode("publisher", context=context)
        local_pub = publisher.create_publisher(String, "/local", 10)
        reader = GraphNode("reader", context=context)
        reader.create_tick_subscription(String, "/local", inside.append, 10, when_asked=True)
        reader.create_tick_subscription(String, "/from_outside", outside.append, 10, when_asked=True)
        bus.connect()
        local_pub.publish(String(data="now"))
        bus.drain(1.0)
        assert [m.data for m in inside] == ["now"]  # handed over as published, not waiting
        assert len(reader._pending) == 1 and isinstance(reader._pending[0], PolledSubscription)
        assert reader._pending[0].subscription.topic_name == "/from_outside" and not bus.polled
    finally:
        install(None)
        rclpy.try_shutdown(context=context)


def test_a_topic_from_outside_is_taken_once_for_every_subscriber_of_it_in_the_container(ros_domain):
    """The realtime container's external commands: the plant's subscription taken at its
    period and the recorder's raw copy share one DDS subscription (one take a message),
    each getting every message, in order, with DDS's receive time: the plant at its
    period, the recorder at the next delivery pass (after the step); a subscriber of
    another QoS keeps its own; the plant's gone, the delivery passes take the copy again;
    both gone, the topic's subscription is gone."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import String

    from ddarm_control.graph.intra_process import GraphNode, IntraProcess, install

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain.domain_id)
    bus = IntraProcess()
    install(bus)
    try:
        deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)
        recorded, asked, reliable = [], [], []
        recorder = GraphNode("recorder", context=context)
        copy = recorder.create_subscription(
            String, "/outside", lambda d, info: recorded.append((d, info)), deep, raw=True
        )
        plant = GraphNode("plant", context=context)
        commands = plant.create_tick_subscription(
            String, "/outside", lambda d, info: asked.append((d, info)), tick_qos(), when_asked=True
        )
        other = GraphNode("other", context=context)
        other.create_subscription(String, "/outside", lambda d, info: reliable.append(d), 10, raw=True)
        bus.connect()
        talker = rclpy.create_node("talker", context=context)
        pub = talker.create_publisher(String, "/outside", 10)  # reliable: every reader matches
        deadline = time.monotonic() + 60
        while pub.get_subscription_count() < 2:
            assert time.monotonic() < deadline, "no match"
            time.sleep(0.05)
        time.sleep(0.5)
        assert pub.get_subscription_count() == 2  # the shared one and the reliable one's own
        assert len(plant._pending) == 1 and not any(p in bus.polled for p in plant._pending)
        for k in range(5):
            pub.publish(String(data=f"m{k}"))
        while len(asked) < 5:  # DDS delivers asynchronously; the plant's period takes for both
            assert time.monotonic() < deadline, asked
            plant.take_pending()
            time.sleep(0.02)
        assert recorded == []  # its copies wait for the next delivery pass (after the step)
        bus.drain(1.0, poll=True)
        assert recorded == asked  # the same bytes and DDS's receive time: one take
        assert [deserialize_message(d, String).data for d, _ in asked] == [f"m{k}" for k in range(5)]
        assert len(reliable) == 5  # its own subscription
        plant.destroy_subscription(commands)
        pub.publish(String(data="later"))
        while len(recorded) < 6:  # the plant gone: the delivery passes take the copy again
            assert time.monotonic() < deadline, recorded
            bus.drain(1.0, poll=True)
            time.sleep(0.02)
        assert len(asked) == 5 and not plant._pending
        recorder.destroy_subscription(copy)
        assert len(bus.polled) == 1 and not bus.outside  # the last one gone: its take too (the reliable one stays)
        while pub.get_subscription_count() != 1:  # DDS unmatches it (the reliable one's stays)
            assert time.monotonic() < deadline, pub.get_subscription_count()
            time.sleep(0.05)
    finally:
        install(None)
        rclpy.try_shutdown(context=context)


def test_an_outside_take_is_shared_only_with_a_subscriber_it_serves_as_its_own_would():
    """``PolledSubscription.shares``: raw bytes of the same type, the same history,
    reliability and durability, and a queue no deeper than the shared one's (the
    recorder's 1000 serves the plant's 10, not the other way round)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from ddarm_control.graph.run import PolledSubscription
    from ddarm_msgs.msg import JointCommand

    class Hidden:  # no DDS: the rule alone
        def create_subscription(self, *args, **kwargs) -> None:
            return None

    def qos(depth, reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE):
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=reliability, durability=durability)

    shared = PolledSubscription(Hidden(), JointCommand, "/c", print, qos(1000), raw=True)
    assert shared.shares(JointCommand, qos(10)) and shared.shares(JointCommand, qos(1000))
    assert not shared.shares(JointCommand, qos(1001))
    assert not shared.shares(String, qos(10))
    assert not shared.shares(JointCommand, qos(10, reliability=ReliabilityPolicy.RELIABLE))
    assert not shared.shares(JointCommand, qos(10, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    keep_all = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    assert not shared.shares(JointCommand, keep_all)
    assert not PolledSubscription(Hidden(), JointCommand, "/c", print, qos(1000)).shares(JointCommand, qos(10))
