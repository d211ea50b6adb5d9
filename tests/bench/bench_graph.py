"""Benchmark (not a test): how fast DDArm runs against its own limits.

    source ros2_ws/env.sh && python tests/bench/bench_graph.py [--seconds 10] [--runs 3] [--json FILE]

Same scenario for every row: all six joints tracking sinusoids with full feedforward,
recorder on, 1 kHz. Rows: a bare Pinocchio loop of the arm (aba + PD, semi-implicit
Euler: the floor); the same loop with the plant's integrator (RK4: four aba per tick,
the like-for-like floor); the RK4 loop in C++ (the compiled floor); ``ddarm simulate``
with the compiled core and with the Python core; the graph's transport floors (floors.py:
the lockstep exchange of a tick with no work, over DDS between two processes and through
the container's hand-over); the graph
in each layout (every node in one process; the six servos composed in one process; one
process per node). Median of --runs. Prints real-time factors (simulated s / wall s),
per-tick wall time, CPU per simulated second per process, messages per tick, re-sends
and whether every tick is in the bag; ``--json FILE`` writes the same rows
(``floor_euler``, ``floor_rk4``, ``simulate``, ``floor_middleware``, ``floor_in_process``, ``graph_container``, ``graph_composed``,
``graph_separate``, ``graph_realtime``) to compare runs; the table of tests/bench/README.md
is made from them (``make doc-bench-table``). The last row runs the plant on the
wall clock (``--realtime``): its tick period and how fresh the servos' commands are.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import yaml

from ddarm_description.model import build_model
from ddarm_description.params import load_arm_params
from ddarm_sim.plant.plant import Plant
from ddarm_sim.runs.launch import Launcher
from ddarm_sim.runs.plan import run_plan
from ddarm_sim.runs.processes import graph_env
from ddarm_sim.runs.scenario import load_scenario
from ddarm_sim.runs.simulate import simulate


def scenario_file(seconds: float, directory: Path) -> Path:
    amplitudes = [10.0, 10.0, 10.0, 20.0, 20.0, 20.0]
    freqs = [0.5, 0.5, 1.0, 1.0, 1.5, 1.5]
    data = {
        "name": "bench",
        "description": "issue 8 benchmark",
        "duration_s": seconds,
        "initial_position_deg": [0.0, 45.0, 0.0, -45.0, 0.0, 0.0],
        "reference": [
            {"type": "sinusoid", "joint": f"joint_{i + 1}", "amplitude_deg": a, "frequency_hz": f}
            for i, (a, f) in enumerate(zip(amplitudes, freqs))
        ],
        "feedforward": {"components": "full"},
    }
    path = directory / "bench.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def bare_pinocchio(seconds: float, scheme: str = "semi_implicit_euler") -> float:
    """A bare loop: gravity + PD torque, aba, one integration step per 1 ms tick."""
    from ddarm_sim.plant.integrator import SCHEMES

    integrate = None if scheme == "semi_implicit_euler" else SCHEMES[scheme]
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
        if integrate is None:  # inline: nothing but the physics
            a = pin.aba(model, data, q, v, tau)
            v = v + dt * a
            q = q + dt * v
        else:
            q, v = integrate(q, v, dt, lambda qq, vv: pin.aba(model, data, qq, vv, tau).copy())
    return seconds / (time.perf_counter() - t0)


def compiled_floor(seconds: float) -> float:
    """The RK4 floor's loop in C++ (ddarm_core.floor_rk4): the physical limit of the
    compiled core on the day, the same integrator with nothing but the physics."""
    import ddarm_core

    model = build_model(load_arm_params())
    q0 = np.radians([0.0, 45.0, 0.0, -45.0, 0.0, 0.0])
    kp, kd = np.array([500.0, 500, 100, 50, 5, 5]), np.array([50.0, 50, 10, 5, 0.5, 0.5])
    return seconds / ddarm_core.floor_rk4(model.saveToString(), q0, int(seconds * 1000), 1e-3, kp, kd)


def in_process(path: Path, core: str = "compiled") -> tuple[float, float, float]:
    """``simulate`` with ``core``: (real-time factor, wall us per tick, of which
    ``Plant.step`` alone: the plant stepped again through the voltages the run commanded,
    tick by tick, without servos or tape)."""
    before = os.environ.get("DDARM_CORE")
    os.environ["DDARM_CORE"] = core
    try:
        return _in_process(path)
    finally:
        os.environ.pop("DDARM_CORE") if before is None else os.environ.update(DDARM_CORE=before)


def _in_process(path: Path) -> tuple[float, float, float]:
    s = load_scenario(path)
    t0 = time.perf_counter()
    tape = simulate(s)
    whole = time.perf_counter() - t0
    plant = Plant(load_arm_params(), run_plan(s).plant, s.q0)
    volts = np.asarray(tape.voltage[:-1])
    t0 = time.perf_counter()
    for u in volts:
        plant.step(u)
    return s.duration_s / whole, whole / len(volts) * 1e6, (time.perf_counter() - t0) / len(volts) * 1e6


def external_controller(domain_id: int) -> subprocess.Popen:
    """A controller outside the graph for every joint: DDArm's example PD controller
    (ddarm_control/examples, a plain rclpy node answering every /joint_states) with the
    paper's designed gains, started as a user starts it (OWN_CONTROLLER.md)."""
    from ament_index_python.packages import get_package_prefix

    from ddarm_control.controller import ControllerSpec, servo_config

    params = load_arm_params()
    configs = [servo_config(params, ControllerSpec(), j, np.zeros(6)) for j in params.joint_names]
    exe = Path(get_package_prefix("ddarm_control")) / "lib" / "ddarm_control" / "example_controller"
    argv = [sys.executable, str(exe), "--ros-args", "-p", f"joints:=[{','.join(params.joint_names)}]"]
    argv += ["-p", f"kp:=[{','.join(repr(c.kp) for c in configs)}]"]
    argv += ["-p", f"kv:=[{','.join(repr(c.kv) for c in configs)}]"]
    return subprocess.Popen(argv, env=graph_env(domain_id), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def realtime(path: Path, layout: str = "composed", external: bool = False) -> dict:
    """The plant on the wall clock (``ddarm launch --realtime``): how close to its 1 ms
    period it steps and how fresh the commands are; ``external``: every joint commanded by
    a controller in a process of its own (``--external``, ``external_controller``)."""
    domain_id = 150 + os.getpid() % 80
    params = load_arm_params()
    controller = external_controller(domain_id) if external else None
    try:
        with tempfile.TemporaryDirectory() as d:
            with open(os.devnull, "w") as null:
                result = Launcher(
                    path,
                    Path(d) / "run",
                    realtime=True,
                    quiet=True,
                    out=null,
                    layout=layout,  # type: ignore[arg-type]
                    domain_id=domain_id,
                    external=tuple(params.joint_names) if external else (),
                ).run()
            if result.exit_code != 0:
                raise RuntimeError(f"realtime run failed: {result.failed_node}")
    finally:
        if controller is not None:
            controller.send_signal(signal.SIGINT)
            try:
                controller.wait(timeout=20)
            except subprocess.TimeoutExpired:
                controller.kill()
    done = result.summary
    if done is None or not done.realtime:
        raise RuntimeError(f"no realtime closing status from the plant: {done}")
    counts = (done.fresh or 0) + (done.stale or 0) + (done.missing or 0)
    seconds = load_scenario(path).duration_s  # on the wall clock: simulated s are wall s
    return {
        "cpu_per_sim_s": {name: (c or 0.0) / seconds for name, c in (result.cpu_running_s or {}).items()},
        "layout": layout,
        "external_controller": external,
        "p50_ms": done.p50_ms,
        "p99_ms": done.p99_ms,
        "fresh": done.fresh,
        "stale": done.stale,
        "missing": done.missing,
        "fresh_fraction": done.fresh / counts if counts else None,
        "age_p50_ms": done.age_p50_ms,
        "age_p99_ms": done.age_p99_ms,
    }


#: the sweep throughput row: trials of a 20 s step_joint_4 run each (long enough that a
#: trial is mostly simulation, as a sweep's are), on one local worker, then on two
SWEEP_TRIALS = 96


def sweep_throughput(directory: Path, workers: int) -> float:
    """Trials per second of wall time of ``ddarm sweep`` with ``workers`` local workers
    (the LocalCluster's start included, as a user waits for it)."""
    from ddarm_sim.sweeps.sweep import sweep

    directory = Path(tempfile.mkdtemp(dir=directory))  # fresh: a sweep resumes what it finds done
    spec = directory / f"throughput_{workers}.yaml"
    axes = [
        {"key": "plant.payload_kg", "linspace": {"start": 0.0, "stop": 3.0, "num": SWEEP_TRIALS}},
        {"key": "duration_s", "values": [20.0]},
    ]
    spec.write_text(
        yaml.safe_dump({"name": "throughput", "scenario": "step_joint_4", "axes": axes, "metrics": ["delay_time_ms"]})
    )
    t0 = time.perf_counter()
    sweep(spec, directory / f"sweep_{workers}", workers=workers)
    return SWEEP_TRIALS / (time.perf_counter() - t0)


def graph(path: Path, layout: str, record: bool = True) -> dict:
    """One graph run: real-time factor, per-tick wall p50/p99, resends, CPU per
    simulated second per process, messages per tick (from the bag; none unrecorded)."""
    from ddarm_control.graph import announce
    from ddarm_sim.recording.bag import info

    sim = load_scenario(path).duration_s
    with tempfile.TemporaryDirectory() as d:
        with open(os.devnull, "w") as null:
            result = Launcher(path, Path(d) / "run", layout=layout, quiet=True, out=null, record=record).run()
        if result.exit_code != 0:
            raise RuntimeError(f"graph run failed: {result.failed_node}")
        log = (Path(d) / "run" / "logs" / ("container.log" if layout == "container" else "plant.log")).read_text()
        topics = info(result.bag).topics if record else {}
    times = [float(line.split("[")[2].split("]")[0]) for line in log.splitlines() if announce.PROGRESS in line]
    rtf = (len(times) - 1) / (times[-1] - times[0]) if len(times) >= 2 else sim / result.wall_time_s
    done = result.summary
    if done is None:
        raise RuntimeError(f"no closing status from the plant: {log[-500:]}")
    # each process's CPU from "graph ready" to its end (its imports and set-up left out)
    cpu = {name: (c or 0.0) / sim for name, c in (result.cpu_running_s or {}).items()}
    ticks = round(sim * 1000) + 1
    per_tick = {
        n: c
        for n, (_, c) in topics.items()
        if n in ("/joint_states", "/clock", "/ddarm/ground_truth", "/ddarm/drive_state") or n.endswith("/command")
    }
    return {
        "rtf": rtf,
        "p50_ms": done.p50_ms,
        "p99_ms": done.p99_ms,
        "resends": done.resends,
        "cpu_per_sim_s": cpu,
        "messages_per_tick": sum(c for _, c in topics.values()) / ticks,
        "fewest_per_tick_topic": (min(per_tick.values()) if len(per_tick) == 10 else 0, ticks),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--json", metavar="FILE", help="write every row to FILE as JSON")
    args = ap.parse_args()
    import rclpy

    machine = (
        f"{os.cpu_count()} cores, {platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()}, pinocchio {pin.__version__}, "
        f"rclpy (Jazzy) {getattr(rclpy, '__version__', '7.1.6')}"
    )
    print(f"machine: {machine}")
    rows: dict = {"machine": machine, "seconds": args.seconds, "runs": args.runs}
    with tempfile.TemporaryDirectory() as d:
        path = scenario_file(args.seconds, Path(d))
        floor = statistics.median(bare_pinocchio(args.seconds) for _ in range(args.runs))
        floor_rk4 = statistics.median(bare_pinocchio(args.seconds, "rk4") for _ in range(args.runs))
        floor_compiled = statistics.median(compiled_floor(args.seconds) for _ in range(args.runs))
        core, tick_us, step_us = (statistics.median(x) for x in zip(*(in_process(path) for _ in range(args.runs))))
        py_core, py_tick_us, py_step_us = (
            statistics.median(x) for x in zip(*(in_process(path, "python") for _ in range(args.runs)))
        )
        rows["floor_euler"], rows["floor_rk4"] = {"rtf": floor}, {"rtf": floor_rk4}
        rows["floor_compiled_rk4"] = {"rtf": floor_compiled}
        rows["simulate"] = {
            "rtf": core,
            "of_floor_euler": core / floor,
            "of_floor_rk4": core / floor_rk4,
            "of_floor_compiled_rk4": core / floor_compiled,
            "tick_us": tick_us,
            "plant_step_us": step_us,
        }
        rows["simulate_python"] = {
            "rtf": py_core,
            "of_floor_euler": py_core / floor,
            "tick_us": py_tick_us,
            "plant_step_us": py_step_us,
        }
        print(f"{'bare Pinocchio loop (aba + PD, Euler), floor':48s} {floor:8.2f} x real time", flush=True)
        print(f"{'same loop with the plant RK4 (4 aba per tick)':48s} {floor_rk4:8.2f} x real time", flush=True)
        print(f"{'the RK4 loop compiled (C++): the compiled floor':48s} {floor_compiled:8.2f} x real time", flush=True)
        print(
            f"{'ddarm simulate (the compiled core)':48s} {core:8.2f} x real time   "
            f"{core / floor_compiled:.3f} of the compiled floor (target >= 0.5), "
            f"{core / floor:.3f} of the Euler floor (target >= 0.3)",
            flush=True,
        )
        print(f"    a tick {tick_us:.1f} us; Plant.step alone, called tick by tick from Python, {step_us:.1f} us")
        print(
            f"{'ddarm simulate, the Python core':48s} {py_core:8.2f} x real time   a tick {py_tick_us:.0f} us, "
            f"Plant.step {py_step_us:.0f} us",
            flush=True,
        )
        from floors import in_process_floor, middleware_floor, realtime_floor  # tests/bench/floors.py

        floors = {
            "floor_middleware": statistics.median(middleware_floor(args.seconds) for _ in range(args.runs)),
            "floor_in_process": statistics.median(in_process_floor(args.seconds) for _ in range(args.runs)),
        }
        for key, value in floors.items():
            rows[key] = {"rtf": value}
        print(
            f"{'lockstep exchange over DDS, no work: middleware floor':48s} {floors['floor_middleware']:8.2f} x real time"
        )
        print(f"{'the same in one process: in-process floor':48s} {floors['floor_in_process']:8.2f} x real time")
        floor_of = {"container": "floor_in_process", "composed": "floor_middleware", "separate": "floor_middleware"}
        # the targets are ratios to the floors of the same run (#35): the machine's speed
        # moves from day to day, a layout's share of what its transport allows does not
        for label, layout, target in (
            ("graph, every node in one process (container)", "container", 0.5),
            ("graph, servos composed, recorder on", "composed", 0.5),
            ("graph, one process per node, recorder on", "separate", 0.3),
        ):
            runs = sorted((graph(path, layout) for _ in range(args.runs)), key=lambda r: r["rtf"])
            r = runs[len(runs) // 2]  # the median run
            complete = r["fewest_per_tick_topic"][0] >= r["fewest_per_tick_topic"][1]
            rows[f"graph_{layout}"] = {
                **{k: v for k, v in r.items() if k != "fewest_per_tick_topic"},
                "of_simulate": r["rtf"] / core,
                "of_floor": r["rtf"] / floors[floor_of[layout]],
                "of_floor_euler": r["rtf"] / floor,
                "target_of_floor": target,
                "bag_complete": complete,
            }
            print(
                f"{label:48s} {r['rtf']:8.2f} x real time   {r['rtf'] / core:.3f} of simulate, "
                f"{r['rtf'] / floors[floor_of[layout]]:.3f} of its floor (target >= {target:g}), "
                f"{r['rtf'] / floor:.3f} of the Euler floor",
                flush=True,
            )
            print(
                f"    tick wall p50 {r['p50_ms']:.3f} ms, p99 {r['p99_ms']:.3f} ms; "
                f"{r['messages_per_tick']:.1f} recorded messages per tick; {r['resends']} re-sends; "
                f"bag {'complete' if complete else 'INCOMPLETE'} "
                f"(fewest messages on a per-tick topic: {r['fewest_per_tick_topic'][0]} of {r['fewest_per_tick_topic'][1]} ticks)"
            )
            print(
                "    CPU s per simulated s: " + ", ".join(f"{k} {v:.2f}" for k, v in sorted(r["cpu_per_sim_s"].items()))
            )
        runs = sorted((realtime_floor(args.seconds) for _ in range(args.runs)), key=lambda r: r["fresh_fraction"])
        rows["floor_realtime"] = r = runs[len(runs) // 2]  # the median run
        print(
            f"{'the exchange on the wall clock, no work':48s} commands fresh {r['fresh']}, stale {r['stale']} "
            f"(joint-ticks, {100 * r['fresh_fraction']:.1f} % fresh), age p50 {r['age_p50_ms']} ms, "
            f"p99 {r['age_p99_ms']} ms",
            flush=True,
        )
        for key, label, layout, external in (
            ("graph_realtime_composed", "graph, realtime (wall clock), servos composed", "composed", False),
            ("graph_realtime_container", "graph, realtime, container + external controller", "container", True),
            ("graph_realtime_container_own", "graph, realtime, container (its default)", "container", False),
        ):
            r = realtime(path, layout, external)
            rows[key] = r
            print(
                f"{label:48s} tick wall p50 {r['p50_ms']:.3f} ms, "
                f"p99 {r['p99_ms']:.3f} ms (period 1 ms); commands fresh {r['fresh']}, stale {r['stale']}, "
                f"missing {r['missing']} (joint-ticks, {100 * (r['fresh_fraction'] or 0):.1f} % fresh), "
                f"age p50 {r['age_p50_ms']} ms, p99 {r['age_p99_ms']} ms",
                flush=True,
            )
        rows["graph_realtime"] = rows["graph_realtime_composed"]  # the key of earlier rows
        one, two = (statistics.median(sweep_throughput(Path(d), w) for _ in range(args.runs)) for w in (1, 2))
        rows["sweep_throughput"] = {"trials": SWEEP_TRIALS, "per_s_1": one, "per_s_2": two, "speedup": two / one}
        print(
            f"{'ddarm sweep, 1 and 2 local workers':48s} {one:.2f} and {two:.2f} trials/s: "
            f"{two / one:.2f}x (target >= 1.6x)",
            flush=True,
        )
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2) + "\n")
        print(f"rows written to {args.json}")


if __name__ == "__main__":
    main()
