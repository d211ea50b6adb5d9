"""Benchmark (not a test): the memory a recording keeps for its MCAP summary, per chunk.

    source ros2_ws/env.sh && python tests/bench/bag_index_memory.py [BAG]

The MCAP writer keeps one chunk index for every chunk it has written until its file is
closed (the summary lists them all), so a recorder grows with its file. This measures
what one chunk costs a ``BagWriter`` (the process's resident memory, as the writer is
Rust's: foxglove-sdk's mcap-rust, outside Python's heap; DDArm's ten per-tick topics
written into chunks of one tick each) and, given a bag (a run directory's ``bag``), how
many chunks that run made per simulated second: the recorder closes a chunk at each
flush (``flush_period_s`` of wall time) and at each ``chunk_size`` of messages. Then
what a ``BagWriter`` holds after each 2000 chunks, in one file and split into a file per
2000 chunks (the recorder's ``max_file_duration_s``).
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

from mcap.reader import make_reader

from ddarm_sim.recording.writer import BagWriter

TOPICS = [f"/t{i}" for i in range(10)]


def resident() -> int:
    """The process's resident memory (bytes)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def held(split_s: float, files: int, chunks_per_file: int = 2000) -> list[float]:
    """Resident memory (MB) a ``BagWriter`` has grown by after each ``chunks_per_file``
    chunks, ``files`` times: one chunk a tick (a flush each), ten topics, files of
    ``split_s`` of log time (0: one file)."""
    period_ns = int((split_s or 1.0) * 1e9) // chunks_per_file
    grown = []
    with tempfile.TemporaryDirectory() as d:
        with BagWriter(Path(d) / "bag", split_s=split_s) as bag:
            for t in TOPICS:
                bag.add_topic(t, "std_msgs/msg/String", "", "")
            before = resident()
            for k in range(files * chunks_per_file):
                for t in TOPICS:
                    bag.write(t, bytes(200), k * period_ns)
                bag.flush()
                if (k + 1) % chunks_per_file == 0:
                    grown.append((resident() - before) / 1e6)
    return grown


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
    one, split = held(0.0, 5), held(1.0, 5)
    per_chunk = (one[-1] - one[0]) * 1e6 / (2000 * (len(one) - 1))  # the first 2000: the allocator's start
    print(f"a BagWriter keeps {per_chunk:.0f} B per chunk written (ten channels a chunk)")
    print("grown after each 2000 chunks, one file:       " + ", ".join(f"{x:.2f}" for x in one) + " MB")
    print("grown after each 2000 chunks, a file of each: " + ", ".join(f"{x:.2f}" for x in split) + " MB")
    if args.bag:
        n, ticks = chunks_of(args.bag)
        per_hour = n / ticks * 3.6e6
        print(
            f"{args.bag}: {n} chunks for {ticks} ticks, {n / ticks * 1000:.2f} per simulated s: "
            f"{per_hour:.0f} chunks, {per_hour * per_chunk / 1e6:.1f} MB of chunk indexes, per simulated hour"
        )


if __name__ == "__main__":
    main()
