"""The bags, ROS-free: a written bag reads back message for message (independently, with
rosbags), a killed writer's file is recovered up to its last flush, and the tick coverage
counts what is missing, repeated and late."""
from __future__ import annotations

import struct
import warnings

import pytest
from mcap.writer import IndexType, Writer
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from ddarm_sim.recording.bag import BagFile, BagTruncatedWarning, BagWriter, info, qos_dict, qos_profiles_yaml, read_messages, recover
from ddarm_sim.recording.tick_coverage import TickCoverage, stamp_ns

QOS = qos_profiles_yaml([qos_dict("best_effort", "volatile")])


def clock_cdr(ns: int) -> bytes:
    """A rosgraph_msgs/Clock in CDR (little endian): what the recorder receives."""
    return b"\x00\x01\x00\x00" + struct.pack("<iI", *divmod(ns, 1_000_000_000))


def test_a_written_bag_reads_back_exactly_and_rosbags_agrees(tmp_path):
    with BagWriter(tmp_path / "bag") as bag:
        bag.add_topic("/clock", "rosgraph_msgs/msg/Clock", QOS, "")
        for k in range(100):
            bag.write("/clock", clock_cdr(k * 1_000_000), k * 1_000_000, k * 1_000_000)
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
        bag.write("/clock", clock_cdr(k), k, k)
    bag.flush()
    bag._stream.close()                     # killed: no summary, no metadata.yaml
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
        bag.write("/clock", clock_cdr(k * 1_000_000), k * 1_000_000, k * 1_000_000)
        if k % 10 == 9:
            bag.flush()
            ends.append(bag._stream.tell())
    bag._stream.close()
    path = tmp_path / "bag" / "bag_0.mcap"
    cut = (ends[2] + ends[3]) // 2                              # into the fourth chunk
    path.write_bytes(path.read_bytes()[:cut])
    with pytest.warns(BagTruncatedWarning) as caught:
        f = BagFile(tmp_path / "bag")
    assert len(caught) == 1
    text = str(caught[0].message)
    assert "read 30 messages, logged up to 0.029 s" in text and f"from the first {ends[2]} of its {cut} bytes" in text, text
    assert f.length_s == pytest.approx(0.029)
    got = [log for _, log, _ in read_messages(f)]
    assert got == [k * 1_000_000 for k in range(30)]
    assert [log for _, log, _ in read_messages(f, end_ns=5_000_000)] == [k * 1_000_000 for k in range(5)]


def test_a_whole_file_without_a_summary_is_read_without_a_warning(tmp_path):
    """Another writer's MCAP (no index, no statistics, no summary section, but its footer
    and closing magic): every message read, in written order, and not called truncated."""
    path = tmp_path / "other.mcap"
    with open(path, "wb") as f:
        writer = Writer(f, index_types=IndexType.NONE, repeat_channels=False, repeat_schemas=False,
                        use_statistics=False, use_summary_offsets=False)
        writer.start("ros2", "another writer")
        schema = writer.register_schema("rosgraph_msgs/msg/Clock", "ros2msg",
                                        b"builtin_interfaces/Time clock\n" + b"=" * 80
                                        + b"\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n")
        channel = writer.register_channel("/clock", "cdr", schema)
        written = [3, 1, 2, 5, 4]                       # log times (ms), not in order
        for ms in written:
            writer.add_message(channel, ms * 1_000_000, clock_cdr(ms * 1_000_000), ms * 1_000_000)
        writer.finish()
    with warnings.catch_warnings():
        warnings.simplefilter("error")                  # no warning of any kind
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
    for k in (0, 0, 1, 2, 5, 3, 6):         # 0 re-sent, 3 and 4 missing, then 3 late
        cov.add("/joint_states", clock_cdr(k * 1_000_000))
    t = cov.topics["/joint_states"]
    assert (t.first, t.last, t.missing, t.repeats, t.late) == (0, 6, 2, 1, 1)
    assert cov.summary().startswith("ticks MISSING in the bag: {'/joint_states': 2}")
    complete = TickCoverage(1_000_000)
    for k in range(10):
        complete.add("/clock", clock_cdr(k * 1_000_000))
    assert complete.summary() == "every tick 0..9 of 1 per-tick topics recorded (0 repeats)"
    assert stamp_ns(b"\x00\x00\x00\x00" + struct.pack(">iI", 3, 5)) == 3_000_000_005    # big endian too
