"""Benchmark (not a test): the memory a recording keeps for its MCAP summary, per chunk.

    source ros2_ws/env.sh && python tests/bench/bag_index_memory.py [BAG]

The MCAP writer keeps one chunk index for every chunk it has written until its file is
closed (the summary lists them all), so a recorder grows with its file. This measures
what one chunk index costs (``tracemalloc`` of the ``mcap`` writer writing DDArm's ten
per-tick topics into small chunks) and, given a bag (a run directory's ``bag``), how many
chunks that run made per simulated second: the recorder closes a chunk at each flush
(``flush_period_s`` of wall time) and at each ``chunk_size`` of messages. Then what a
``BagWriter`` holds after each 2000 chunks, in one file and split into a file per 2000
chunks (the recorder's ``max_file_duration_s``).
"""

from __future__ import annotations

import argparse
import tempfile
import tracemalloc
from pathlib import Path

from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer


def bytes_per_chunk(channels: int = 10, chunks: int = 5000) -> float:
    """Python heap the writer keeps per written chunk (its chunk index)."""
    out = tempfile.TemporaryFile()  # on disk: only the writer's own memory counts
    writer = Writer(out, compression=CompressionType.NONE, chunk_size=1 << 20)  # only the flushes end chunks
    writer.start(profile="ros2", library="bench")
    schema = writer.register_schema("s", "ros2msg", b"")
    ids = [writer.register_channel(f"/t{i}", "cdr", schema, {}) for i in range(channels)]
    payload = bytes(200)
    tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    for k in range(chunks):
        for c in ids:
            writer.add_message(c, k * 1_000_000, payload, k * 1_000_000, 0)
        writer.flush()  # one chunk a tick
    grown = tracemalloc.get_traced_memory()[0] - before
    tracemalloc.stop()
    out.close()
    return grown / chunks


def split_memory(split_s: float, files: int, chunks_per_file: int = 2000) -> list[float]:
    """Python heap (MB) a ``BagWriter`` holds after each of ``files`` files, one chunk a
    tick (a flush each), ten topics, files of ``split_s`` of log time."""
    from ddarm_sim.recording.writer import BagWriter

    period_ns = int(split_s * 1e9) // chunks_per_file
    held = []
    with tempfile.TemporaryDirectory() as d:
        tracemalloc.start()
        before = tracemalloc.get_traced_memory()[0]
        with BagWriter(Path(d) / "bag", split_s=split_s) as bag:
            topics = [f"/t{i}" for i in range(10)]
            for t in topics:
                bag.add_topic(t, "std_msgs/msg/String", "", "")
            for k in range(files * chunks_per_file):
                for t in topics:
                    bag.write(t, bytes(200), k * period_ns)
                bag.flush()
                if (k + 1) % chunks_per_file == 0:
                    held.append((tracemalloc.get_traced_memory()[0] - before) / 1e6)
        tracemalloc.stop()
    return held


def chunks_of(bag: Path) -> tuple[int, int]:
    """(chunks, /joint_states messages) of a bag's summary."""
    with open(next(bag.glob("*.mcap")), "rb") as f:
        summary = make_reader(f).get_summary()
    ticks = next(
        summary.statistics.channel_message_counts[c.id] for c in summary.channels.values() if c.topic == "/joint_states"
    )
    return len(summary.chunk_indexes), ticks


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bag", nargs="?", type=Path, help="a recorded bag directory")
    args = ap.parse_args()
    per_chunk = bytes_per_chunk()
    print(f"the mcap writer keeps {per_chunk:.0f} B per chunk written (ten channels a chunk)")
    one, split = split_memory(0.0, 4), split_memory(1.0, 4)
    print("held after each 2000 chunks, one file:       " + ", ".join(f"{x:.2f}" for x in one) + " MB")
    print("held after each 2000 chunks, a file of each: " + ", ".join(f"{x:.2f}" for x in split) + " MB")
    if args.bag:
        n, ticks = chunks_of(args.bag)
        per_hour = n / ticks * 3.6e6
        print(
            f"{args.bag}: {n} chunks for {ticks} ticks, {n / ticks * 1000:.2f} per simulated s: "
            f"{per_hour:.0f} chunks, {per_hour * per_chunk / 1e6:.1f} MB of chunk indexes, per simulated hour"
        )


if __name__ == "__main__":
    main()
