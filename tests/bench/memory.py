"""Memory benchmark (not a test): peak RSS of ``ddarm simulate`` against the run's length.

    source ros2_ws/env.sh && python tests/bench/memory.py [--seconds 60 300] [--scenario NAME]

Runs ``ddarm simulate`` of the scenario (default: the soak's, all six joints on slow
sinusoids with full feedforward) for each duration in a fresh process, writing to a
temporary directory, and prints per run the peak RSS (the child's ru_maxrss), the wall
time and what was written (tape.npz, or the streamed tape/). Memory that does not grow
with the run is what this shows: a long run's tape goes to disk as it runs and its
reference is sampled one window at a time (ddarm_sim/README.md, "Long runs").
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

from soak import soak_scenario      # the soak's motion (this directory)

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
    proc = subprocess.Popen([sys.executable, "-m", "ddarm_sim.cli", "simulate", str(path), "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"ddarm simulate {path} failed ({proc.returncode}): {proc.stderr.read()}")
    return usage.ru_maxrss / 1024, time.monotonic() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, nargs="+", default=[60.0, 300.0], help="simulated durations")
    ap.add_argument("--scenario", help="a shipped scenario to lengthen (default: six sinusoids)")
    args = ap.parse_args()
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
