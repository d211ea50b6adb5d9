"""The bags, ROS-free: a written bag reads back message for message (independently, with
rosbags), a killed writer's file is recovered up to its last flush, and the tick coverage
counts what is missing, repeated and late."""

from __future__ import annotations

import struct
import warnings

import pytest
import yaml
from mcap.writer import IndexType, Writer
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from ddarm_sim.recording.bag import BagFile, BagTruncatedWarning, info, read_messages
from ddarm_sim.recording.recover import recover
from ddarm_sim.recording.schemas import qos_dict, qos_profiles_yaml
from ddarm_sim.recording.tick_coverage import TickCoverage, stamp_ns
from ddarm_sim.recording.writer import BagWriter
from ddarm_sim.testing import as_killed

QOS = qos_profiles_yaml([qos_dict("best_effort", "volatile")])


def clock_cdr(ns: int) -> bytes:
    """A rosgraph_msgs/Clock in CDR (little endian): what the recorder receives."""
    return b"\x00\x01\x00\x00" + struct.pack("<iI", *divmod(ns, 1_000_000_000))


def test_a_written_bag_reads_back_exactly_and_rosbags_agrees(tmp_path):
    with BagWriter(tmp_path / "bag") as bag:
        bag.add_topic("/clock", "rosgraph_msgs/msg/Clock", QOS, "")
        for k in range(100):
            bag.write("/clock", clock_cdr(k * 1_000_000), k * 1_000_000)
    summary = info(tmp_path / "bag")
    assert summary.topics == {"/clock": ("rosgraph_msgs/msg/Clock", 100)} and summary.duration_s == pytest.approx(0.099)
    got = [(log, m.clock.sec * 10**9 + m.clock.nanosec) for _, log, m in read_messages(tmp_path / "bag")]
    assert got == [(k * 1_000_000, k * 1_000_000) for k in range(100)]
    with AnyReader([tmp_path / "bag"], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        assert sum(1 for _ in reader.messages()) == 100


def test_a_killed_writer_is_recovered_up_to_its_last_flush(tmp_path):
    bag = BagWriter(tmp_path / "bag")
    bag.add_topic("/clock", "rosgraph_msgs/msg/Clock", QOS, "")
    for k in range(50):
        bag.write("/clock", clock_cdr(k), k)
    bag.flush()
    as_killed(bag)  # no summary, no metadata.yaml
    with pytest.warns(BagTruncatedWarning, match="read 50 messages, logged up to 0.000 s"):
        assert info(tmp_path / "bag").topics["/clock"][1] == 50
    assert recover(tmp_path / "bag").topics["/clock"][1] == 50
    assert (tmp_path / "bag" / "metadata.yaml").is_file() and info(tmp_path / "bag").topics["/clock"][1] == 50


def test_a_truncated_bag_is_read_up_to_its_damaged_tail_with_a_warning(tmp_path):
    """Three chunks flushed (ticks 0-29), a fourth cut in its middle: the first three are
    read, in order, and the warning says how much of the file was readable."""
    bag = BagWriter(tmp_path / "bag")
    bag.add_topic("/clock", "rosgraph_msgs/msg/Clock", QOS, "")
    ends = []
    for k in range(40):
        bag.write("/clock", clock_cdr(k * 1_000_000), k * 1_000_000)
        if k % 10 == 9:
            bag.flush()
            ends.append(bag.file.stat().st_size)
    as_killed(bag)
    path = tmp_path / "bag" / "bag_0.mcap"
    cut = (ends[2] + ends[3]) // 2  # into the fourth chunk
    path.write_bytes(path.read_bytes()[:cut])
    with pytest.warns(BagTruncatedWarning) as caught:
        f = BagFile(tmp_path / "bag")
    assert len(caught) == 1
    text = str(caught[0].message)
    assert (
        "read 30 messages, logged up to 0.029 s" in text and f"from the first {ends[2]} of its {cut} bytes" in text
    ), text
    assert f.length_s == pytest.approx(0.029)
    got = [log for _, log, _ in read_messages(f)]
    assert got == [k * 1_000_000 for k in range(30)]
    assert [log for _, log, _ in read_messages(f, end_ns=5_000_000)] == [k * 1_000_000 for k in range(5)]


def test_a_whole_file_without_a_summary_is_read_without_a_warning(tmp_path):
    """Another writer's MCAP (no index, no statistics, no summary section, but its footer
    and closing magic): every message read, in written order, and not called truncated."""
    path = tmp_path / "other.mcap"
    with open(path, "wb") as f:
        writer = Writer(
            f,
            index_types=IndexType.NONE,
            repeat_channels=False,
            repeat_schemas=False,
            use_statistics=False,
            use_summary_offsets=False,
        )
        writer.start("ros2", "another writer")
        schema = writer.register_schema(
            "rosgraph_msgs/msg/Clock",
            "ros2msg",
            b"builtin_interfaces/Time clock\n"
            + b"=" * 80
            + b"\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n",
        )
        channel = writer.register_channel("/clock", "cdr", schema)
        written = [3, 1, 2, 5, 4]  # log times (ms), not in order
        for ms in written:
            writer.add_message(channel, ms * 1_000_000, clock_cdr(ms * 1_000_000), ms * 1_000_000)
        writer.finish()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no warning of any kind
        f = BagFile(path)
        assert f.truncation is None and f.topics() == {"/clock": ("rosgraph_msgs/msg/Clock", 5)}
        assert (f.start_ns, f.end_ns) == (1_000_000, 5_000_000)
        assert [m.clock.nanosec // 1_000_000 for _, _, m in read_messages(f)] == written
        assert [log // 1_000_000 for _, log, _ in read_messages(f, end_ns=3_500_000)] == [3, 1, 2]


def test_a_file_that_is_not_mcap_is_refused_naming_it(tmp_path):
    (tmp_path / "x.mcap").write_bytes(b"not a bag" * 10)
    with pytest.raises(ValueError, match=r"x.mcap: not an MCAP file"):
        BagFile(tmp_path / "x.mcap")


def test_a_bag_directory_is_never_overwritten(tmp_path):
    (tmp_path / "bag").mkdir()
    with pytest.raises(FileExistsError):
        BagWriter(tmp_path / "bag")


def test_tick_coverage_counts_missing_repeated_and_late_ticks():
    cov = TickCoverage(1_000_000)
    for k in (0, 0, 1, 2, 5, 3, 6):  # 0 re-sent, 3 and 4 missing, then 3 late
        cov.add("/joint_states", k * 1_000_000)
    t = cov.topics["/joint_states"]
    assert (t.first, t.last, t.missing, t.repeats, t.late) == (0, 6, 2, 1, 1)
    assert cov.summary().startswith("ticks MISSING in the bag: {'/joint_states': 2}")
    complete = TickCoverage(1_000_000)
    for k in range(10):
        complete.add("/clock", k * 1_000_000)
    assert complete.summary() == "every tick 0..9 of 1 per-tick topics recorded (0 repeats)"


def test_a_stamp_is_read_from_either_byte_order_and_none_from_bytes_that_hold_none():
    assert stamp_ns(clock_cdr(3_000_001_000)) == 3_000_001_000
    assert stamp_ns(b"\x00\x00\x00\x00" + struct.pack(">iI", 3, 5)) == 3_000_000_005  # big endian too
    assert stamp_ns(b"") is None and stamp_ns(b"\x00\x01\x00\x00\x01") is None  # too short
    assert stamp_ns(b"\x00\x01\x00\x00" + struct.pack("<iI", -1, 0)) is None  # before 1970
    assert stamp_ns(b"\x00\x01\x00\x00" + struct.pack("<iI", 1, 10**9)) is None  # nanosec > 1 s


def write_clock_bag(path, seconds: float, split_s: float = 0.0, *, close: bool = True) -> BagWriter:
    """/clock and /tick at 100 Hz of log time for ``seconds``."""
    bag = BagWriter(path, split_s=split_s)
    bag.add_topic("/clock", "rosgraph_msgs/msg/Clock", QOS, "")
    for k in range(int(seconds * 100)):
        t = k * 10_000_000
        if k == 50:  # a topic that appears late
            bag.add_topic("/late", "rosgraph_msgs/msg/Clock", QOS, "")
        bag.write("/clock", clock_cdr(t), t)
        if k >= 50:
            bag.write("/late", clock_cdr(t + 1), t)
    if close:
        bag.close()
    return bag


def test_a_split_bag_reads_back_as_the_same_bag_in_one_file_and_rosbags_agrees(tmp_path):
    """10 s of log time in files of 2 s: five files, each its own 2 s, metadata.yaml listing
    them (rosbag2's split layout); read back message for message as the unsplit bag."""
    write_clock_bag(tmp_path / "one", 10.0)
    write_clock_bag(tmp_path / "split", 10.0, split_s=2.0)
    files = sorted(p.name for p in (tmp_path / "split").glob("*.mcap"))
    assert files == [f"split_{i}.mcap" for i in range(5)]
    meta = yaml.safe_load((tmp_path / "split" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["relative_file_paths"] == files and meta["message_count"] == 1950
    assert [f["message_count"] for f in meta["files"]] == [350, 400, 400, 400, 400]
    assert [f["starting_time"]["nanoseconds_since_epoch"] for f in meta["files"]] == [i * 2 * 10**9 for i in range(5)]
    one, split = BagFile(tmp_path / "one"), BagFile(tmp_path / "split")
    assert (
        split.topics()
        == one.topics()
        == {"/clock": ("rosgraph_msgs/msg/Clock", 1000), "/late": ("rosgraph_msgs/msg/Clock", 950)}
    )
    assert (split.start_ns, split.end_ns) == (one.start_ns, one.end_ns)
    rows = lambda b: [(ch.topic, m.log_time, m.data) for _, ch, m in b.messages()]  # noqa: E731
    assert rows(split) == rows(one)
    window = lambda b: [(ch.topic, m.log_time) for _, ch, m in b.messages({"/late"}, 5_000_000_000, 3_000_000_000)]  # noqa: E731
    assert window(split) == window(one) and len(window(split)) == 200
    with AnyReader([tmp_path / "split"], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        assert sum(1 for _ in reader.messages()) == 1950


def test_a_split_bag_frees_each_file_s_writer_and_its_chunk_indexes(tmp_path):
    """What bounds a long recording's memory: a closed file's writer is gone."""
    import gc
    import sys

    bag = write_clock_bag(tmp_path / "bag", 1.0, split_s=0.5, close=False)
    first = bag.writer
    for k in range(100, 160):  # into the third file
        bag.write("/clock", clock_cdr(k * 10_000_000), k * 10_000_000)
    gc.collect()
    assert len(bag.files) == 4 and sys.getrefcount(first) == 2  # this test's name and the call's argument
    with pytest.raises(Exception, match="closed"):
        first.flush()
    bag.close()


def test_a_split_bag_killed_in_its_last_file_is_read_with_a_warning_and_recovered(tmp_path):
    bag = write_clock_bag(tmp_path / "bag", 5.0, split_s=2.0, close=False)
    bag.flush()
    as_killed(bag)  # in its third file: no summary, no metadata.yaml
    with pytest.warns(BagTruncatedWarning, match="bag_2.mcap: truncated"):
        f = BagFile(tmp_path / "bag")
    assert f.topics() == {"/clock": ("rosgraph_msgs/msg/Clock", 500), "/late": ("rosgraph_msgs/msg/Clock", 450)}
    assert recover(tmp_path / "bag").topics == f.topics()
    meta = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert [x["message_count"] for x in meta["files"]] == [350, 400, 200]
    with AnyReader([tmp_path / "bag"], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        assert sum(1 for _ in reader.messages()) == 950


def test_a_split_bag_whose_files_number_their_channels_differently_is_read_by_topic(tmp_path):
    """Another writer's split bag (rosbag2 may register topics in another order in each
    file): each topic is one channel of the bag, its messages mapped onto it."""
    bag = tmp_path / "bag"
    bag.mkdir()
    for i, order in enumerate((["/a", "/b"], ["/b", "/a"])):
        with open(bag / f"bag_{i}.mcap", "wb") as f:
            w = Writer(f)
            w.start(profile="ros2", library="test")
            sid = w.register_schema("rosgraph_msgs/msg/Clock", "ros2msg", b"builtin_interfaces/Time clock\n")
            ids = {topic: w.register_channel(topic, "cdr", sid, {}) for topic in order}
            for k in range(10):
                t = (i * 10 + k) * 1_000_000
                w.add_message(ids["/a"], t, clock_cdr(t), t)
                if k < 3:
                    w.add_message(ids["/b"], t, clock_cdr(t + 1), t)
            w.finish()
    f = BagFile(bag)
    assert f.topics() == {"/a": ("rosgraph_msgs/msg/Clock", 20), "/b": ("rosgraph_msgs/msg/Clock", 6)}
    got = [(topic, log, m.clock.nanosec) for topic, log, m in f.decoded()]
    assert [g for g in got if g[0] == "/b"] == [
        ("/b", t, t + 1) for t in (0, 1_000_000, 2_000_000, 10_000_000, 11_000_000, 12_000_000)
    ]
    assert [g[1] for g in got if g[0] == "/a"] == [k * 1_000_000 for k in range(20)]
