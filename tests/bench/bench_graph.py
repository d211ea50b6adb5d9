"""Benchmark (not a test): how fast DDArm runs against its own limits (issue 8).

    source ros2_ws/env.sh && python tests/bench/bench_graph.py [--seconds 10] [--runs 3]

Same scenario for every row: all six joints tracking sinusoids with full feedforward,
recorder on, 1 kHz. Rows: a bare Pinocchio loop of the arm (aba + PD, the floor);
``ddarm simulate`` (the project's core in-process); the graph with the six servos
composed in one process; the graph with one process per node. Median of --runs.
Prints real-time factors (simulated s / wall s) and per-tick wall time.
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import yaml

from ddarm_description.model import build_model
from ddarm_description.params import load_arm_params
from ddarm_sim.launch import Launcher
from ddarm_sim.scenario import load_scenario
from ddarm_sim.simulate import simulate


def scenario_file(seconds: float, directory: Path) -> Path:
    amplitudes = [10.0, 10.0, 10.0, 20.0, 20.0, 20.0]
    freqs = [0.5, 0.5, 1.0, 1.0, 1.5, 1.5]
    data = {"name": "bench", "description": "issue 8 benchmark", "duration_s": seconds,
            "initial_position_deg": [0.0, 45.0, 0.0, -45.0, 0.0, 0.0],
            "reference": [{"type": "sinusoid", "joint": f"joint_{i + 1}", "amplitude_deg": a, "frequency_hz": f}
                          for i, (a, f) in enumerate(zip(amplitudes, freqs))],
            "feedforward": {"components": "full"}}
    path = directory / "bench.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def bare_pinocchio(seconds: float) -> float:
    params = load_arm_params()
    model = build_model(params)
    data = model.createData()
    q, v = np.radians([0.0, 45.0, 0.0, -45.0, 0.0, 0.0]), np.zeros(6)
    q_ref = q.copy()
    kp, kd = np.array([500.0, 500, 100, 50, 5, 5]), np.array([50.0, 50, 10, 5, 0.5, 0.5])
    n, dt = int(seconds * 1000), 1e-3
    t0 = time.perf_counter()
    for _ in range(n):
        tau = pin.computeGeneralizedGravity(model, data, q) + kp * (q_ref - q) - kd * v
        a = pin.aba(model, data, q, v, tau)
        v = v + dt * a
        q = q + dt * v
    return seconds / (time.perf_counter() - t0)


def in_process(path: Path) -> float:
    s = load_scenario(path)
    t0 = time.perf_counter()
    simulate(s)
    return s.duration_s / (time.perf_counter() - t0)


def graph(path: Path, composed: bool) -> float:
    with tempfile.TemporaryDirectory() as d:
        with open(os.devnull, "w") as null:
            launcher = Launcher(path, Path(d) / "run", composed=composed, quiet=True, out=null)
            result = launcher.run()
        if result.exit_code != 0:
            raise RuntimeError(f"graph run failed: {result.failed_node}")
        log = (Path(d) / "run" / "logs" / "plant.log").read_text()
    # the plant's own wall time from its first to its last tick (start-up excluded)
    times = [float(line.split("[")[2].split("]")[0]) for line in log.splitlines() if "progress: t =" in line]
    sim = load_scenario(path).duration_s
    if len(times) >= 2:
        return (len(times) - 1) * 1.0 / (times[-1] - times[0])
    return sim / result.wall_time_s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    import rclpy
    print(f"machine: {os.cpu_count()} cores, {platform.processor() or platform.machine()}, "
          f"Python {platform.python_version()}, pinocchio {pin.__version__}, rclpy (Jazzy) {getattr(rclpy, '__version__', '7.1.6')}")
    with tempfile.TemporaryDirectory() as d:
        path = scenario_file(args.seconds, Path(d))
        rows = [("bare Pinocchio loop (aba + PD), floor", lambda: bare_pinocchio(args.seconds)),
                ("ddarm simulate (core in-process)", lambda: in_process(path)),
                ("graph, servos composed, recorder on", lambda: graph(path, True)),
                ("graph, one process per node, recorder on", lambda: graph(path, False))]
        results = {}
        for label, fn in rows:
            values = [fn() for _ in range(args.runs)]
            results[label] = statistics.median(values)
            print(f"{label:45s} {results[label]:8.2f} x real time  ({1.0 / results[label]:.3f} ms wall per 1 ms tick)",
                  flush=True)
        floor = results[rows[0][0]]
        print(f"\nratios to the floor: " + ", ".join(f"{k.split(',')[0]}: {v / floor:.3f}" for k, v in results.items()))


if __name__ == "__main__":
    main()
