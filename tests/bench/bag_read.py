"""Benchmark (not a test): how long a bag takes to read into a tape.

    source ros2_ws/env.sh && python tests/bench/bag_read.py [--bag BAG] [--seconds 30] [--runs 2]

Without ``--bag``, records a run of the bench's scenario (``--seconds`` of simulated time,
container layout) first. Then, alternating ``--runs`` times: ``bag_to_tape`` (the
per-tick topics read as columns, analysis/bag_tape.py) and the second formulation its
test checks it against (every message decoded by mcap_ros2, then looked up tick by tick:
ddarm_sim/test/test_bag_tape.py ``tape_by_messages``), each in seconds and in seconds of
reading a simulated second; and whether the two tapes are equal.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE), str(HERE.parents[1] / "ddarm_sim" / "test")]


def record(seconds: float, directory: Path) -> Path:
    from bench_graph import scenario_file

    from ddarm_sim.runs.launch import Launcher

    with open(os.devnull, "w") as null:
        result = Launcher(
            scenario_file(seconds, directory), directory / "run", layout="container", quiet=True, out=null
        ).run()
    if result.exit_code != 0:
        raise SystemExit(f"the run failed: {result.failed_node}")
    return result.bag


def main() -> int:
    from test_bag_tape import tape_by_messages

    from ddarm_sim.analysis.bag_tape import bag_to_tape
    from ddarm_sim.analysis.tape import FIELDS

    ap = argparse.ArgumentParser()
    ap.add_argument("--bag", type=Path)
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--runs", type=int, default=2)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        bag = args.bag or record(args.seconds, Path(d))
        for _ in range(args.runs):
            times, tapes = {}, {}
            for name, read in (("columns", bag_to_tape), ("messages", tape_by_messages)):
                t0 = time.perf_counter()
                tapes[name] = read(bag)
                times[name] = time.perf_counter() - t0
            simulated = tapes["columns"].time_s[-1]
            same = all(
                np.array_equal(getattr(tapes["columns"], f), getattr(tapes["messages"], f), equal_nan=True)
                for f in FIELDS
            )
            print(
                ", ".join(f"{n} {t:.2f} s ({t / simulated:.3f} s a simulated second)" for n, t in times.items())
                + f"; {simulated:g} s simulated; tapes equal: {same}",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
