"""Benchmark (not a test): the memory a recording keeps for its MCAP summary, per chunk.

    source ros2_ws/env.sh && python tests/bench/bag_index_memory.py [BAG]

The MCAP writer keeps one chunk index for every chunk it has written until the bag is
closed (the summary lists them all), so a recorder grows with its bag. This measures
what one chunk index costs (``tracemalloc`` of the ``mcap`` writer writing DDArm's ten
per-tick topics into small chunks) and, given a bag (a run directory's ``bag``), how many
chunks that run made per simulated second: the recorder closes a chunk at each flush
(``flush_period_s`` of wall time) and at each ``chunk_size`` of messages.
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
    out = tempfile.TemporaryFile()                     # on disk: only the writer's own memory counts
    writer = Writer(out, compression=CompressionType.NONE, chunk_size=channels * 200)
    writer.start(profile="ros2", library="bench")
    schema = writer.register_schema("s", "ros2msg", b"")
    ids = [writer.register_channel(f"/t{i}", "cdr", schema, {}) for i in range(channels)]
    payload = bytes(200)
    tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    for k in range(chunks):
        for c in ids:
            writer.add_message(c, k * 1_000_000, payload, k * 1_000_000, 0)
        writer.flush()                                 # one chunk a tick
    grown = tracemalloc.get_traced_memory()[0] - before
    tracemalloc.stop()
    out.close()
    return grown / chunks


def chunks_of(bag: Path) -> tuple[int, int]:
    """(chunks, /joint_states messages) of a bag's summary."""
    with open(next(bag.glob("*.mcap")), "rb") as f:
        summary = make_reader(f).get_summary()
    ticks = next(summary.statistics.channel_message_counts[c.id]
                 for c in summary.channels.values() if c.topic == "/joint_states")
    return len(summary.chunk_indexes), ticks


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bag", nargs="?", type=Path, help="a recorded bag directory")
    args = ap.parse_args()
    per_chunk = bytes_per_chunk()
    print(f"the mcap writer keeps {per_chunk:.0f} B per chunk written (ten channels a chunk)")
    if args.bag:
        n, ticks = chunks_of(args.bag)
        per_hour = n / ticks * 3.6e6
        print(f"{args.bag}: {n} chunks for {ticks} ticks, {n / ticks * 1000:.2f} per simulated s: "
              f"{per_hour:.0f} chunks, {per_hour * per_chunk / 1e6:.1f} MB of chunk indexes, per simulated hour")


if __name__ == "__main__":
    main()
