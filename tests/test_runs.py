"""Runs: launch -> record -> analyse through real processes; bags read back by the
independent rosbags library; replay; interruption; bit-identity with simulate."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from ddarm_control.graph import announce
from ddarm_sim.analysis.bag_tape import bag_to_tape
from ddarm_sim.recording import bag as bagmod
from ddarm_sim.recording.recover import recover
from ddarm_sim.recording.writer import BagWriter
from ddarm_sim.runs.launch import Launcher
from ddarm_sim.runs.scenario import find_scenario, load_scenario
from ddarm_sim.runs.simulate import simulate
from ddarm_sim.testing import SAME_BITS, as_killed, pick_domain_id, processes_with

pytestmark = pytest.mark.ros
SHORT = "step_joint_6"


@pytest.fixture(scope="module")
def launched(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("run")
    # the plant's closing status as published, not its log line (the recorder's may be read
    # from its log: it exits at once, ``FINAL_STATUS_TIMEOUT_S``)
    hear_last_words = announce.RunEvents.hear_last_words
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(
            announce.RunEvents,
            "hear_last_words",
            lambda events, source, log: None if source == "plant" else hear_last_words(events, source, log),
        )
        result = Launcher(find_scenario(SHORT), run_dir, quiet=True, node_params=SAME_BITS).run()
    assert result.exit_code == 0, (run_dir / "logs").glob("*.log")
    assert result.coverage is not None and result.coverage.complete, result.coverage
    return result


def test_a_bag_takes_less_disk_a_tick_than_the_launcher_s_room_check_assumes(launched):
    """``ddarm launch`` refuses a run whose bag would not fit the disk at
    BAG_BYTES_PER_TICK a tick (from a one-hour soak's bag, runs/launch.py): a short run's
    bag, its one-off messages (robot description, the whole reference in one window)
    included, takes less; a new per-tick topic or a larger message would show here."""
    from ddarm_sim.runs.launch import BAG_BYTES_PER_TICK

    ticks = load_scenario(find_scenario(SHORT)).num_ticks + 1
    size = sum(f.stat().st_size for f in launched.bag.iterdir())
    assert size / ticks < BAG_BYTES_PER_TICK, (size, ticks)


def test_the_plant_s_and_the_recorder_s_closing_statuses_reach_the_launcher(launched):
    """The typed closing statuses the launcher and the benchmark read (ddarm_control/graph/
    announce.py): the plant's last tick is the scenario's, the recorder has every tick up
    to it; the logs say the same in words."""
    summary, coverage = launched.summary, launched.coverage
    ticks = load_scenario(find_scenario(SHORT)).num_ticks
    assert summary is not None and summary.tick == ticks and not summary.realtime, summary
    assert summary.cpu_s > 0 and summary.p99_ms >= summary.p50_ms > 0
    assert coverage is not None and (coverage.first_tick, coverage.last_tick, coverage.complete) == (0, ticks, True)
    logs = launched.bag.parent / "logs"
    plant = announce.last_line((logs / "plant.log").read_text(), announce.FINISHED)
    recorder = announce.last_line((logs / "recorder.log").read_text(), announce.RECORDER_CLOSED)
    assert (plant, recorder) == (summary.text(), coverage.line())


def test_bag_layout_is_rosbag2(launched):
    bag = launched.bag
    assert (bag / "metadata.yaml").is_file() and (bag / f"{bag.name}_0.mcap").is_file()
    import yaml

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    from mcap.reader import make_reader

    with open(bag / f"{bag.name}_0.mcap", "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        schema = next(s for s in summary.schemas.values() if s.name == "sensor_msgs/msg/JointState")
        assert schema.encoding == "ros2msg" and b"MSG: std_msgs/Header" in schema.data
        assert b"=" * 80 in schema.data and b"MSG: builtin_interfaces/Time" in schema.data
        for ch in summary.channels.values():
            assert ch.message_encoding == "cdr"
            assert "offered_qos_profiles" in ch.metadata and ch.metadata["topic_type_hash"].startswith("RIHS01_")
        assert any(m.name == "rosbag2" for m in reader.iter_metadata())


def test_a_channel_registered_after_its_publisher_left_is_described_as_while_it_lived(ros_domain):
    """A status a node sends while it shuts down can reach the recorder after the node has
    left the graph: its channel gets the QoS the graph publishes it with and the installed
    type's hash, which must equal what the live publisher reports (rmw's own hash)."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from ddarm_control.graph.topics import JOINT_STATES, REFERENCE, publisher_qos, status_topic
    from ddarm_msgs.msg import SampledTrajectory
    from ddarm_sim.nodes.recorder_node import channel_metadata

    topics = {
        status_topic("servo_joint_1"): ("diagnostic_msgs/msg/DiagnosticArray", DiagnosticArray),
        JOINT_STATES: ("sensor_msgs/msg/JointState", JointState),
        REFERENCE: ("ddarm_msgs/msg/SampledTrajectory", SampledTrajectory),
    }
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain.domain_id)
    try:
        node = Node("publisher", context=context)
        for name, (_, msg_type) in topics.items():
            node.create_publisher(msg_type, name, publisher_qos(name))
        for name, (type_name, _) in topics.items():
            deadline = time.monotonic() + 30.0  # discovery within the process
            while not (infos := node.get_publishers_info_by_topic(name)) and time.monotonic() < deadline:
                time.sleep(0.05)
            live = channel_metadata(name, type_name, infos)
            assert live[1].startswith("RIHS01_") and "reliability" in live[0], (name, live)
            assert channel_metadata(name, type_name, []) == live, name
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_rosbags_reads_every_message_with_the_mcap_counts(launched):
    """A QoS text mismatch between metadata.yaml and a channel makes rosbags read zero
    messages for that topic, silently: the counts must equal the MCAP statistics."""
    stats = bagmod.info(launched.bag)
    with AnyReader([launched.bag]) as reader:
        counts: dict[str, int] = {}
        js = []
        for conn, _t, raw in reader.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == "/joint_states":
                js.append(reader.deserialize(raw, conn.msgtype))
    assert counts == {name: c for name, (_, c) in stats.topics.items()}
    # every tick once (the plant also re-sends a state while it waits: same stamp, same data)
    by_stamp = {}
    for m in js:
        key = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
        assert key not in by_stamp or list(by_stamp[key].position) == list(m.position)
        by_stamp[key] = m
    assert len(by_stamp) == load_scenario(find_scenario(SHORT)).num_ticks + 1
    # decoded content equals what was published: the in-process run's encoder readings
    tape = simulate(load_scenario(find_scenario(SHORT)))
    positions = np.array([by_stamp[k].position for k in sorted(by_stamp)])
    np.testing.assert_array_equal(positions, tape.position)


def test_launched_graph_equals_simulate_bit_for_bit(launched):
    """Issue 4's topic-level test too: plant + six servos + feedforward + trajectory
    track a step on joint 6 through DDS, identical to the in-process closed loop."""
    recorded = bag_to_tape(launched.bag)
    expected = simulate(load_scenario(find_scenario(SHORT)))
    for name in ("position", "velocity", "true_position", "true_velocity", "voltage", "torque", "feedforward"):
        np.testing.assert_array_equal(getattr(recorded, name), getattr(expected, name), err_msg=name)


def test_a_recording_split_into_files_gives_the_simulate_bits_with_every_tick_in_it(tmp_path):
    """The recorder's ``max_file_duration_s`` (rosbag2's --max-bag-duration) at 0.2 s for a
    0.6 s run: four files, every tick of every per-tick topic in one of them, read back as
    one bag with ``ddarm simulate``'s bits; rosbags reads the same messages."""
    from ddarm_sim.testing import assert_same_bits

    params = {**SAME_BITS, "recorder": {"max_file_duration_s": 0.2}}
    result = Launcher(find_scenario(SHORT), tmp_path / "run", quiet=True, node_params=params).run()
    assert result.exit_code == 0 and result.coverage is not None and result.coverage.complete, result.coverage
    files = sorted(p.name for p in result.bag.glob("*.mcap"))
    assert files == [f"bag_{i}.mcap" for i in range(4)]
    assert_same_bits(result.bag, find_scenario(SHORT))
    summary = bagmod.info(result.bag)
    assert "files: 4 (bag_0.mcap .. bag_3.mcap)" in summary.text().splitlines()
    counts = summary.topics
    with AnyReader([result.bag]) as reader:
        assert sum(1 for _ in reader.messages()) == sum(n for _, n in counts.values())


def test_the_bag_has_the_arm_for_viewers_and_tf_chains_to_the_dh_frames(launched):
    """/robot_description and /tf_static once, /tf at 50 Hz stamped with the state's
    stamp; the tip frame chained from the bag's /tf_static and /tf equals Table 1's DH
    chain at the recorded joint positions (1e-9 m); /tf's type hash is Jazzy's."""
    from ddarm_description.kinematics import dh_frames
    from ddarm_description.kinematics.urdf_tree import quaternion_matrix
    from ddarm_description.params import load_arm_params

    arm = load_arm_params()
    counts = bagmod.info(launched.bag).topics
    assert counts["/robot_description"][1] == 1 and counts["/tf_static"][1] == 1
    # ticks 0, 20, ..., 600: from tick 0 (the recorder waits for it: tick 0's /tf goes out
    # again with each re-sent state until the recorder is recording, the same stamp and
    # data), the last may be lost with a best-effort /joint_states at the end
    tfs = [m for _, _, m in bagmod.read_messages(launched.bag, {"/tf"})]
    stamps = [bagmod_stamp(m.transforms[0]) for m in tfs]
    assert len(set(stamps)) in (30, 31) and {s for s in stamps if stamps.count(s) > 1} <= {0}, stamps
    states = {bagmod_stamp(m): m for _, _, m in bagmod.read_messages(launched.bag, {"/joint_states"})}
    parent: dict[str, tuple[str, np.ndarray]] = {}

    def take(transforms) -> None:
        for t in transforms:
            m = np.eye(4)
            r, p = t.transform.rotation, t.transform.translation
            m[:3, :3] = quaternion_matrix(r.x, r.y, r.z, r.w)
            m[:3, 3] = (p.x, p.y, p.z)
            parent[t.child_frame_id] = (t.header.frame_id, m)

    for _, _, m in bagmod.read_messages(launched.bag, {"/tf_static"}):
        take(m.transforms)
    checked = 0
    for m in tfs:
        take(m.transforms)
        stamp = bagmod_stamp(m.transforms[0])
        assert stamp % 20_000_000 == 0 and (checked > 0 or stamp == 0)
        assert all(bagmod_stamp(t) == stamp for t in m.transforms)
        frame, pose = "dh_frame_6", np.eye(4)
        while frame in parent:
            frame, step = parent[frame][0], parent[frame][1]
            pose = step @ pose
        assert frame == "base_link"
        q = np.array(states[stamp].position)
        tip = dh_frames(arm, q)[-1]
        assert np.abs(pose[:3, 3] - tip[:3, 3]).max() < 1e-9 and np.abs(pose[:3, :3] - tip[:3, :3]).max() < 1e-9
        checked += 1
    assert checked == counts["/tf"][1]
    import yaml

    meta = yaml.safe_load((launched.bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    hashes = {
        t["topic_metadata"]["name"]: t["topic_metadata"]["type_description_hash"]
        for t in meta["topics_with_message_count"]
    }
    assert hashes["/tf"] == "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"


def test_animate_writes_the_arm_from_the_bag_s_tf(launched, tmp_path):
    """The frames' arm is the DH chain at the recorded positions (from /tf), the ghost the
    reference's; --start/--end/--fps choose the frames; the GIF has one image per frame."""
    from PIL import Image

    from ddarm_description.kinematics import dh_frames
    from ddarm_description.params import load_arm_params
    from ddarm_sim.analysis.animation import frames_from_bag

    arm = load_arm_params()
    frames = frames_from_bag(launched.bag, fps=10.0, start_s=0.1, end_s=0.5)
    assert np.allclose(frames.time_s, [0.1, 0.2, 0.3, 0.4, 0.5])
    tape = bag_to_tape(launched.bag)
    for k, t in enumerate(frames.time_s):
        row = int(round(t * 1000))
        assert np.abs(frames.arm[k][-2] - dh_frames(arm, tape.position[row])[-1][:3, 3]).max() < 1e-9
        assert np.abs(frames.ghost[k][-2] - dh_frames(arm, tape.reference_position[row])[-1][:3, 3]).max() < 1e-9
    gif = tmp_path / "arm.gif"
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "ddarm_sim.cli",
            "animate",
            str(launched.bag),
            "--out",
            str(gif),
            "--fps",
            "10",
            "--end",
            "0.3",
            "--view",
            "30,20",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    assert "4 frames" in out.stdout and "frame 4/4" in out.stderr  # the summary, the progress bar
    assert Image.open(gif).n_frames == 4
    bad = subprocess.run(
        [sys.executable, "-m", "ddarm_sim.cli", "animate", str(launched.bag), "--out", str(tmp_path / "arm.avi")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert bad.returncode == 2 and "the animation is a .gif" in bad.stderr


def bagmod_stamp(msg) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def test_analyze_writes_report_and_figures(launched):
    out = subprocess.run(
        [sys.executable, "-m", "ddarm_sim.cli", "analyze", str(launched.bag), "--scenario", SHORT],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    # the bag's reading shows its progress (a line each tenth when piped), to the end
    shown = [
        line.rsplit(" ", 1)[1] for line in out.stdout.splitlines() if line.startswith("[analyze] reading the bag:")
    ]
    assert shown[-1] == "100.0%" and shown == sorted(shown, key=lambda p: float(p[:-1])) and len(shown) >= 5, out.stdout
    report = launched.bag.parent / "report.md"
    png = launched.bag.parent / "figures" / "run.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "![arm](figures/arm.png)" in report.read_text()  # the arm's key frames
    # the report says how the run ran, with the gains the servo nodes themselves logged
    text = report.read_text()
    assert "## The run" in text and "ddarm launch: layout composed, lockstep" in text, text[:1500]
    logged = re.search(
        r"servo joint_6 ready: Kp (\S+) V/rad, Kv (\S+) V s/rad",
        (launched.bag.parent / "logs" / "servos.log").read_text(),
    )
    assert f"joint_6 Kp {logged.group(1)} V/rad, Kv {logged.group(2)} V s/rad" in text
    assert "noise: none" in text and "interrupted" not in text
    import json

    assert json.loads((launched.bag.parent / "metrics.json").read_text())["joint_6"]["settled"] is True
    assert (launched.bag.parent / "figures" / "arm.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the report's numbers are the metrics of the bag's tape (4 significant digits)
    values = dict(
        line.strip("|").replace(" ", "").split("|")
        for line in report.read_text().splitlines()
        if line.startswith("| ") and not line.startswith("| metric")
    )
    from ddarm_sim.analysis.metrics import step_metrics

    m = step_metrics(bag_to_tape(launched.bag), 5, start_s=0.05)
    assert float(values["delay_time_ms"]) == pytest.approx(m.delay_time_s * 1e3, rel=1e-3)
    assert float(values["settling_time_ms"]) == pytest.approx(m.settling_time_s * 1e3, rel=1e-3)
    assert float(values["peak_speed_deg_s"]) == pytest.approx(np.degrees(m.peak_speed_rad_s), rel=1e-3)


def test_bag_info_and_cli_help():
    out = subprocess.run([sys.executable, "-m", "ddarm_sim.cli", "--help"], capture_output=True, text=True)
    assert out.returncode == 0
    for sub in ("launch", "simulate", "record", "bag", "replay", "analyze", "run-main"):
        r = subprocess.run([sys.executable, "-m", "ddarm_sim.cli", sub, "--help"], capture_output=True, text=True)
        assert r.returncode == 0 and "usage" in r.stdout


def test_replay_republishes_in_order_with_the_recorded_spacing(launched, ros_domain):
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from ddarm_control.graph.topics import tick_qos

    received = []
    ros_domain.probe.node.create_subscription(
        JointState, "/joint_states", lambda m: received.append((time.monotonic(), m)), tick_qos()
    )
    clocks = ros_domain.probe.subscribe(Clock, "/clock", tick_qos())
    replay = ros_domain.start_argv(
        [sys.executable, "-m", "ddarm_sim.cli", "replay", str(launched.bag), "--rate", "0.5"], "replay"
    )
    ros_domain.probe.spin_until(lambda: not replay.alive(), 120)
    ros_domain.probe.spin_for(0.5)
    assert replay.proc.returncode == 0, replay.log()
    assert len(received) > 100
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in received]
    assert stamps == sorted(stamps)  # in order
    # spacing: 1 ms of log time -> 2 ms of wall time at rate 0.5. Only the bound that holds
    # on a loaded machine: never faster than that pace (less 25 %: the first message heard
    # may come late, after discovery); a rate of 1 would give half the span and fail. How
    # late a loaded machine delivers (an upper bound) is not asserted: 1.62 s for 1.2 s seen
    wall_span = received[-1][0] - received[0][0]
    log_span = (stamps[-1] - stamps[0]) * 1e-9 / 0.5
    assert wall_span >= 0.75 * log_span, (wall_span, log_span)
    assert clocks and max(c.clock.sec * 10**9 + c.clock.nanosec for c in clocks) >= stamps[-1]


def test_replay_sends_the_bag_s_own_messages_from_the_offset_only_and_loops(launched, ros_domain):
    """Content, not only order: every replayed /joint_states equals the bag's message of
    its stamp; --start-offset skips what comes before; --loop starts over (a stamp goes
    back), and --topics leaves the other topics out."""
    from sensor_msgs.msg import JointState

    from ddarm_msgs.msg import ArmState

    recorded = {}
    for _, _log_ns, m in bagmod.read_messages(launched.bag, {"/joint_states"}):
        recorded.setdefault(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, m)
    first_ns, last_ns = min(recorded), max(recorded)
    offset_s = round((last_ns - first_ns) * 0.5e-9, 3)  # the second half
    states = ros_domain.probe.subscribe(JointState, "/joint_states")
    truth = ros_domain.probe.subscribe(ArmState, "/ddarm/ground_truth")
    replay = ros_domain.start_argv(
        [
            sys.executable,
            "-m",
            "ddarm_sim.cli",
            "replay",
            str(launched.bag),
            "--topics",
            "/joint_states",
            "--start-offset",
            str(offset_s),
            "--rate",
            "4",
            "--loop",
        ],
        "replay",
    )
    stamp = lambda m: m.header.stamp.sec * 10**9 + m.header.stamp.nanosec  # noqa: E731
    looped = lambda: any(stamp(b) < stamp(a) for a, b in zip(states, states[1:]))  # noqa: E731
    assert ros_domain.probe.spin_until(looped, 120), f"no second pass in {len(states)} messages"
    replay.stop()
    assert len(states) > 100 and not truth  # --topics: only /joint_states
    for m in states:
        k = stamp(m)
        assert k >= first_ns + int(offset_s * 1e9) - 1_000_000, k  # nothing before the offset
        want = recorded[k]
        assert list(m.name) == list(want.name)
        assert np.array_equal(m.position, want.position) and np.array_equal(m.velocity, want.velocity)
        assert np.array_equal(m.effort, want.effort)


def test_log_times_of_per_tick_messages_are_their_stamps(launched):
    """A replay re-publishes each tick at its own time relative to /clock only if each
    message's log time is its stamp (not the last /clock the recorder had seen)."""
    for topic in ("/joint_states", "/ddarm/ground_truth", "/ddarm/joint_4/command", "/clock"):
        pairs = [
            (log_ns, (m.clock if topic == "/clock" else m.header.stamp))
            for _, log_ns, m in bagmod.read_messages(launched.bag, {topic})
        ]
        assert len(pairs) > 500
        assert all(log_ns == s.sec * 10**9 + s.nanosec for log_ns, s in pairs), topic


@pytest.mark.parametrize(
    "args,expect",
    [
        (["--topics", "/joint_state"], "no topic /joint_state in the bag"),
        (["--start-offset", "5"], "outside the bag's"),
        (["--rate", "0"], "must be > 0"),
    ],
)
def test_replay_that_would_publish_nothing_is_refused(launched, args, expect):
    r = subprocess.run(
        [sys.executable, "-m", "ddarm_sim.cli", "replay", str(launched.bag), *args],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and expect in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_analyze_refuses_a_bag_of_another_scenario(launched):
    r = subprocess.run(
        [sys.executable, "-m", "ddarm_sim.cli", "analyze", str(launched.bag), "--scenario", "step_joint_1"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and "was not recorded from scenario 'step_joint_1'" in r.stderr, r.stderr
    assert "moving joint_6" in r.stderr and "moving joint_1" in r.stderr


def test_a_long_bag_is_analysed_over_its_first_rows_and_says_so(launched, monkeypatch, capsys):
    """A bag longer than HEAD_ROWS ticks (here 200 of its 601) is read up to there only:
    the report says what it covers, and its tape is the whole tape's first rows."""
    from ddarm_sim import cli
    from ddarm_sim.analysis import tape as tapes

    whole = bag_to_tape(launched.bag)
    monkeypatch.setattr(tapes, "HEAD_ROWS", 200)
    assert cli.main(["analyze", str(launched.bag), "--scenario", SHORT]) == 0
    report = (launched.bag.parent / "report.md").read_text()
    assert "0.600 s recorded; metrics and figures over 0.000-0.199 s (200 ticks: a run is analysed up to" in report
    assert cli.main(["analyze", str(launched.bag), "--start", "0.25", "--end", "0.4"]) == 0
    report = (launched.bag.parent / "report.md").read_text()
    assert "0.600 s recorded; metrics and figures over 0.250-0.399 s (150 ticks, `--start` / `--end`)." in report
    assert cli.main(["analyze", str(launched.bag), "--start", "0.3"]) == 0  # the next HEAD_ROWS ticks
    assert (
        "metrics and figures over 0.300-0.499 s (200 ticks: a run is analysed up to"
        in (launched.bag.parent / "report.md").read_text()
    )
    head = bag_to_tape(launched.bag, 200 * 1_000_000)
    assert head.num_rows == 200
    for name in ("position", "velocity", "reference_position", "voltage"):  # the last row's voltage: tick 200's
        np.testing.assert_array_equal(getattr(head, name)[:199], getattr(whole, name)[:199], err_msg=name)


def truncated_copy(bag, target):
    """What a recorder killed half way through the run leaves: the bag's messages written
    again in chunks of 200 (flushed, as the recorder flushes), the writer stopped after half
    of them with the file cut in the middle of its last chunk: no summary, a damaged tail.
    Returns the number of messages in the complete chunks."""
    source = bagmod.BagFile(bag)
    writer = BagWriter(target)
    for ch in source.channels.values():
        writer.add_topic(
            ch.topic,
            source.schemas[ch.schema_id].name,
            ch.metadata["offered_qos_profiles"],
            ch.metadata["topic_type_hash"],
        )
    half = sum(source.counts.values()) // 2
    ends = []
    for i, (_, ch, m) in enumerate(source.messages()):
        writer.write(ch.topic, m.data, m.log_time)
        if i % 200 == 199:
            writer.flush()
            ends.append((writer.file.stat().st_size, i + 1))
        if i + 1 == half:
            break
    as_killed(writer)
    path = target / f"{target.name}_0.mcap"
    data = path.read_bytes()
    # the last flush wrote a chunk record, then its message indexes: cut in the middle of
    # the chunk itself (halfway between two flushes may fall in the indexes, leaving the
    # chunk whole when it compresses well)
    start = ends[-2][0]
    assert data[start] == 0x06, "a chunk record (MCAP opcode 0x06) follows a flush"
    length = int.from_bytes(data[start + 1 : start + 9], "little")
    path.write_bytes(data[: start + 9 + length // 2])
    return ends[-2][1]


@pytest.mark.parametrize("command", ["bag info", "bag recover", "analyze", "replay"])
@pytest.mark.parametrize("kind", ["missing", "empty", "garbage"])
def test_a_bad_bag_file_gives_one_error_line_not_a_traceback(launched, tmp_path, command, kind):
    if kind == "missing":
        target = tmp_path / "no_such_bag"
    elif kind == "empty":
        (tmp_path / "empty").mkdir()
        target = tmp_path / "empty"
    else:
        target = tmp_path / "garbage.mcap"
        target.write_bytes(b"this is not an MCAP file" * 100)
    r = subprocess.run(
        [sys.executable, "-m", "ddarm_sim.cli", *command.split(), str(target)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "Traceback" not in r.stderr and r.stderr.startswith("ddarm: error: ") and str(target) in r.stderr, r.stderr


@pytest.mark.parametrize("command", ["bag info", "analyze", "replay"])
def test_a_truncated_bag_is_read_up_to_its_tail_with_one_warning_line(launched, ros_domain, tmp_path, command):
    """A killed recorder's bag (``ddarm bag recover`` repairs it: tests/test_faults.py)
    is read as far as it can be, saying how much is missing."""
    target = tmp_path / "truncated"
    kept = truncated_copy(launched.bag, target)
    with pytest.warns(bagmod.BagTruncatedWarning):
        readable = bagmod.BagFile(target)
    assert sum(readable.counts.values()) == kept
    r = subprocess.run(
        [sys.executable, "-m", "ddarm_sim.cli", *command.split(), str(target)],
        capture_output=True,
        text=True,
        timeout=180,
        env=ros_domain.env,
    )
    assert r.returncode == 0, (r.stdout, r.stderr)
    warning = [line for line in r.stderr.splitlines() if line.startswith("ddarm: ")]
    assert warning == [f"ddarm: warning: {readable.truncation.text()}"], r.stderr
    assert f"read {kept} messages" in warning[0] and "Traceback" not in r.stderr
    if command == "bag info":
        for topic, (_, count) in readable.topics().items():
            assert re.search(rf"^  {re.escape(topic)} .* {count}$", r.stdout, re.M), (topic, r.stdout)
    elif command == "analyze":
        ticks = bag_to_tape(readable).num_rows
        assert 100 < ticks < 600
        report = (tmp_path / "report.md").read_text()
        assert f"The bag is truncated (its recorder was killed?): {ticks} ticks of the run's 601 are in it" in report
    else:
        clock = readable.topics()["/clock"][1]
        assert f"[replay] {kept - clock} messages published" in r.stdout, r.stdout


def test_a_replay_recorded_again_has_the_replay_duration(launched, ros_domain, tmp_path):
    """``ddarm record`` (receive times) of a ``ddarm replay``: its duration is the
    replay's, not the distance from the replayed /clock to the wall clock."""
    bag = tmp_path / "again"
    rec = ros_domain.start_argv([sys.executable, "-m", "ddarm_sim.cli", "record", "-o", str(bag)], "record")
    assert rec.wait_for_output("recorder ready", 60), rec.log()
    replay = ros_domain.start_argv([sys.executable, "-m", "ddarm_sim.cli", "replay", str(launched.bag)], "replay")
    assert replay.wait(120) and replay.returncode == 0, replay.log()
    rec.stop()
    summary = bagmod.info(bag)
    assert summary.topics["/joint_states"][1] > 100
    assert 0.3 < summary.duration_s < 30.0, summary.text()


def test_sigint_to_launch_leaves_a_complete_bag(tmp_path):
    run_dir = tmp_path / "interrupted"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "ddarm_sim.cli",
            "launch",
            "default",
            "--run-dir",
            str(run_dir),
            "--quiet",
            "--domain-id",
            str(pick_domain_id()),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    deadline = time.monotonic() + 120
    log = ""
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        log += line
        if "simulated 1.000" in line:
            break
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 130, log + out
    from ddarm_sim.analysis.run_header import RunFacts

    facts = RunFacts.read(run_dir)
    assert facts.interrupted and facts.exit_code == 130 and facts.layout == "composed"
    with AnyReader([run_dir / "bag"]) as reader:
        assert sum(1 for _ in reader.messages()) > 1000
    assert not processes_with(str(run_dir))


def test_sigkill_to_recorder_leaves_a_recoverable_bag(ros_domain, tmp_path):
    """A recorder killed while messages come leaves a bag that ``recover`` reads whole, in
    order, with all that was on disk before the kill: a copy of the bag taken while it
    ran, once a copy shows its periodic flush, is what must survive. No bound on the
    machine's speed (what a second of wall time lets it write)."""
    import shutil

    from sensor_msgs.msg import JointState

    bag = tmp_path / "killed"
    rec = ros_domain.start("ddarm_sim", "recorder", params={"output": str(bag), "flush_period_s": 0.5})
    assert rec.wait_for_output("recorder ready")
    pub = ros_domain.probe.node.create_publisher(JointState, "/joint_states", 10)
    assert ros_domain.probe.wait_for_subscribers(pub)
    sent = 0

    def publish(n: int) -> None:
        nonlocal sent
        for _ in range(n):
            msg = JointState(name=["a"], position=[float(sent)])
            msg.header.stamp.sec = sent
            pub.publish(msg)
            sent += 1
            ros_domain.probe.spin_for(0.01)

    def on_disk() -> int:
        """The /joint_states messages a copy of the bag holds now."""
        copy = tmp_path / f"copy_{sent}"
        shutil.copytree(bag, copy)
        try:
            return recover(copy).topics.get("/joint_states", (None, 0))[1]
        except bagmod.BagError:  # nothing readable yet
            return 0

    deadline = time.monotonic() + 30
    while on_disk() == 0:  # flushed while messages keep coming, however slow the machine
        assert time.monotonic() < deadline and rec.alive(), f"no flush in 30 s of {sent} messages: {rec.log()[-2000:]}"
        publish(20)
    publish(20)
    flushed = on_disk()
    publish(20)
    rec.signal(signal.SIGKILL)
    rec.proc.wait()
    assert not (bag / "metadata.yaml").exists()
    summary = recover(bag)
    with AnyReader([bag]) as reader:
        got = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages() if c.topic == "/joint_states"]
    assert summary.topics["/joint_states"][1] == len(got)
    assert 0 < flushed <= len(got) <= sent, (flushed, len(got), sent)
    assert [m.position[0] for m in got] == sorted(m.position[0] for m in got)


def test_one_process_per_servo_gives_the_same_bits(tmp_path):
    result = Launcher(
        find_scenario(SHORT), tmp_path / "separate", layout="separate", quiet=True, node_params=SAME_BITS
    ).run()
    assert result.exit_code == 0
    recorded = bag_to_tape(result.bag)
    expected = simulate(load_scenario(find_scenario(SHORT)))
    np.testing.assert_array_equal(recorded.true_position, expected.true_position)
