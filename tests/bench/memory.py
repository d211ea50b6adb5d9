"""Memory benchmark (not a test): peak RSS of ``ddarm simulate`` against the run's length.

    source ros2_ws/env.sh && python tests/bench/memory.py [--seconds 60 300] [--scenario NAME]
    source ros2_ws/env.sh && python tests/bench/memory.py --seconds 86400 --watch 2700 [--sample-s 60]

Runs ``ddarm simulate`` of the scenario (default: the soak's, all six joints on slow
sinusoids with full feedforward) for each duration in a fresh process, writing to a
temporary directory, and prints per run the peak RSS (the child's ru_maxrss), the wall
time and what was written (tape.npz, or the streamed tape/). Memory that does not grow
with the run is what this shows: a long run's tape goes to disk as it runs and its
reference is sampled one window at a time (ddarm_sim/ddarm_sim/recording/README.md).

``--watch WALL_S``: one run of the (first) duration, its RSS (VmRSS) and the simulated
time it has reached (the rows of its streamed tape) every ``--sample-s``, stopped with
SIGINT after WALL_S of wall time if it has not ended: the memory of a run too long to
finish on the machine's day, against how far it got.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml
from soak import soak_scenario  # the soak's motion (this directory)


def scenario_file(work: Path, seconds: float, base: str | None) -> Path:
    if base:
        from ddarm_sim.runs.scenario import find_scenario

        data = yaml.safe_load(find_scenario(base).read_text())
        data.update(duration_s=seconds)
    else:
        data = soak_scenario(seconds)
    path = work / f"memory_{seconds:g}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def run(path: Path, out: Path) -> tuple[float, float]:
    """(peak RSS in MB, wall s) of one ``ddarm simulate``."""
    t0 = time.monotonic()
    proc = subprocess.Popen(
        [sys.executable, "-m", "ddarm_sim.cli", "simulate", str(path), "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"ddarm simulate {path} failed ({proc.returncode}): {proc.stderr.read()}")
    return usage.ru_maxrss / 1024, time.monotonic() - t0


def _rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def _last_time_s(time_file: Path) -> float:
    """The simulated time of the last row a streamed tape has written (its time_s.npy's
    last float64: the .npy header is 128 bytes); 0 before the first."""
    if not time_file.exists() or time_file.stat().st_size < 136:
        return 0.0
    with open(time_file, "rb") as f:
        f.seek(-8, os.SEEK_END)
        return float(np.frombuffer(f.read(8), dtype="<f8")[0])


def watch(path: Path, out: Path, wall_s: float, sample_s: float) -> int:
    """One run's RSS against its simulated time, sampled; SIGINT after ``wall_s``."""
    import signal

    proc = subprocess.Popen(
        [sys.executable, "-m", "ddarm_sim.cli", "simulate", str(path), "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    t0 = time.monotonic()
    time_file = out / "tape" / "time_s.npy"
    print("| wall (s) | simulated (s) | RSS (MB) |")
    print("|---|---|---|")
    stopped = False
    while True:  # wait4 without waiting: reaped here, its rusage kept
        pid, _, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            break
        print(f"| {time.monotonic() - t0:.0f} | {_last_time_s(time_file):.0f} | {_rss_mb(proc.pid):.0f} |", flush=True)
        if time.monotonic() - t0 > wall_s and not stopped:
            proc.send_signal(signal.SIGINT)
            stopped = True
        time.sleep(sample_s)
    print(
        f"peak RSS {usage.ru_maxrss / 1024:.0f} MB; {'stopped by SIGINT' if stopped else 'ended'} after "
        f"{time.monotonic() - t0:.0f} s wall"
    )
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, nargs="+", default=[60.0, 300.0], help="simulated durations")
    ap.add_argument("--scenario", help="a shipped scenario to lengthen (default: six sinusoids)")
    ap.add_argument("--watch", type=float, metavar="WALL_S", help="one run, its RSS sampled; stopped after WALL_S")
    ap.add_argument("--sample-s", type=float, default=60.0, help="with --watch: wall time between samples")
    ap.add_argument("--out", help="with --watch: where the tape goes (default: a temporary directory)")
    args = ap.parse_args()
    if args.watch is not None:
        with tempfile.TemporaryDirectory(prefix="ddarm-memory-") as tmp:
            path = scenario_file(Path(tmp), args.seconds[0], args.scenario)
            out = Path(args.out) if args.out else Path(tmp) / "out"
            return watch(path, out, args.watch, args.sample_s)
    print("| simulated (s) | peak RSS (MB) | wall (s) | written |")
    print("|---|---|---|---|")
    with tempfile.TemporaryDirectory(prefix="ddarm-memory-") as tmp:
        work = Path(tmp)
        for seconds in args.seconds:
            out = work / f"out_{seconds:g}"
            rss, wall = run(scenario_file(work, seconds, args.scenario), out)
            written = "tape.npz" if (out / "tape.npz").exists() else "tape/ (streamed)"
            print(f"| {seconds:g} | {rss:.0f} | {wall:.0f} | {written} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
