"""The docs' generated tables, each made from the current code.

    python ros2_ws/tools/doc_tables.py [--write] [NAME ...]     (make doc-tables)

Each table lives in a doc between the markers ``<!-- NAME:begin -->`` and
``<!-- NAME:end -->``; without ``--write`` the tables are printed. Tables:
  parameters  ddarm_sim/README.md       every node's parameters (graph/node_parameters.py of each package)
  gains       ddarm_control/README.md   the servo gains at the experiments' configuration
  steps       ddarm_control/README.md   the 10 deg steps of Fig. 9 (``ddarm simulate``)
  speed       ddarm_control/README.md   the 120 deg steps of Fig. 10 and the Fig. 12 tracking
  paper       ddarm_sim/ddarm_sim/experiments/README.md   every row of ``ddarm reproduce --all``
              (read from the report it wrote: DDARM_REPORT, default report/README.md;
              ``make doc-paper-table`` runs it, about 3 min)
  bench       tests/bench/README.md     the speed of every row of tests/bench/bench_graph.py
              (read from the rows it wrote: DDARM_BENCH, default tests/bench/bench.json;
              ``make doc-bench-table`` runs it, about 4 min on an idle machine)
tests/test_foundation.py checks that each documented table is the generated one (``bench``
against the rows committed beside it); tests/test_docs.py runs ``ddarm reproduce --all``
for ``paper`` (a slow test).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


#: the executables that run each node (the table's first column)
EXECUTABLES = {
    "plant": "ddarm_sim plant",
    "servo_joint_i": "ddarm_control servo / servos",
    "servos": "ddarm_control servos",
    "controller_i": "ddarm_control controller",
    "feedforward": "ddarm_control feedforward",
    "trajectory": "ddarm_control trajectory",
    "recorder": "ddarm_sim recorder",
    "state_publisher": "ddarm_sim state_publisher",
    "container": "ddarm_sim container",
    "foxglove_view": "ddarm_sim foxglove_view",
}


def nodes() -> list[tuple[str, list]]:
    from ddarm_sim.runs.node_params import node_declarations

    return [(f"{node} ({EXECUTABLES[node]})", params) for node, params in node_declarations().items()]


def parameters() -> str:
    rows = [
        "| node (executable) | parameter | default | unit | bounds / choices | description |",
        "|---|---|---|---|---|---|",
    ]
    for node, params in nodes():
        for p in params:
            bounds = ", ".join(p.choices) if p.choices else f"[{p.low:g}, {p.high:g}]" if p.low is not None else ""
            default = "(not set)" if p.default is None else p.default
            text = p.description + (" (read-only)" if p.read_only else "")
            rows.append(f"| {node} | `{p.name}` | {default} | {p.unit} | {bounds} | {text} |")
    return "\n".join(rows)


def _design_configuration():
    from ddarm_sim.runs.scenario import find_scenario, load_scenario

    return load_scenario(find_scenario("step_joint_1"))


def gains() -> str:
    from ddarm_control.gains import design_gains
    from ddarm_description.params import load_arm_params

    arm = load_arm_params()
    s = _design_configuration()
    listed = set(arm.identification.joints)
    rows = [
        f"At the experiments' configuration (theta_2 = {s.initial_position_deg[1]:g} deg), damping "
        f"factor {s.controller.damping_factor:g}:",
        "",
        "| joint | J_ii (kg m^2) | tau under feedback (ms) | Kv (V s/rad) | Kp (V/rad) | omega_n (rad/s) |",
        "|---|---|---|---|---|---|",
    ]
    for name, g in zip(arm.joint_names, design_gains(arm, s.q_design, s.controller.damping_factor)):
        source = "Table 4" if name in listed else "rule"
        rows.append(
            f"| {name} | {g.inertia_kg_m2:.4g} | {g.feedback_time_constant_s * 1e3:.1f} ({source}) | "
            f"{g.kv_v_s_per_rad:.4g} | {g.kp_v_per_rad:.4g} | {g.natural_frequency_rad_s:.3g} |"
        )
    return "\n".join(rows)


def steps() -> str:
    from ddarm_description.params import load_arm_params
    from ddarm_sim.analysis.metrics import step_metrics
    from ddarm_sim.experiments.paper_runs import PANELS
    from ddarm_sim.runs.scenario import find_scenario, load_scenario
    from ddarm_sim.runs.simulate import simulate

    arm = load_arm_params()
    paper = dict(zip(arm.results.step_delay_time_s.joints, arm.results.step_delay_time_s.values))
    rows = [
        "| joint | scenario | damping factor | delay time DDArm | paper (5.2) | settling (5 %) | overshoot |",
        "|---|---|---|---|---|---|---|",
    ]
    for name in paper:
        j = arm.index(name) + 1
        for scenario in (PANELS[j][0], f"step_{name}"):
            s = load_scenario(find_scenario(scenario))
            m = step_metrics(simulate(s), j - 1, start_s=s.reference[0].start_s)
            rows.append(
                f"| {name} | `{scenario}` | {s.controller.damping_for(name):g} | {m.delay_time_s * 1e3:.1f} ms | "
                f"{paper[name] * 1e3:.0f} ms | {m.settling_time_s * 1e3:.0f} ms | "
                f"{max(m.overshoot_fraction, 0.0) * 100:.1f} % |"
            )
    return "\n".join(rows)


def speed() -> str:
    """Fig. 10's large steps with and without the brake, and Fig. 12's feedforward
    tracking (how often the brake acts on a reference within the limit)."""
    import math

    from ddarm_description.params import load_arm_params
    from ddarm_sim.analysis.metrics import step_metrics, tracking_metrics
    from ddarm_sim.runs.scenario import find_scenario, load_scenario
    from ddarm_sim.runs.simulate import simulate

    arm = load_arm_params()
    rows = [
        "| scenario | joint | peak speed (true) | of the limit | overshoot | ticks braked |",
        "|---|---|---|---|---|---|",
    ]
    for j in (4, 6):
        for mode in ("brake", "no_brake"):
            name = f"large_step_joint_{j}_{mode}"
            tape = simulate(load_scenario(find_scenario(name)))
            m = step_metrics(tape, j - 1, start_s=0.05)
            rows.append(
                f"| `{name}` | joint_{j} | {math.degrees(m.peak_speed_rad_s):.1f} deg/s | "
                f"{m.peak_speed_rad_s / arm.speed_limit[j - 1] * 100:.1f} % | "
                f"{max(m.overshoot_fraction, 0.0) * 100:.1f} % | {int(tape.brake[:, j - 1].sum())} |"
            )
    rows += [
        "",
        "| scenario | joint 4 RMS error | phase lag | peak reference speed | ticks braked |",
        "|---|---|---|---|---|",
    ]
    for case in ("none", "gravity", "gravity_damping_coulomb", "full"):
        name = f"feedforward_joint_4_{case}"
        tape = simulate(load_scenario(find_scenario(name)))
        m = tracking_metrics(tape, 3, from_s=1.0, frequency_hz=1.0)
        rows.append(
            f"| `{name}` | {math.degrees(m.rms_error_rad):.3f} deg | {math.degrees(m.phase_lag_rad):.2f} deg | "
            f"{math.degrees(abs(tape.reference_velocity[:, 3]).max()):.0f} deg/s | "
            f"{int(tape.brake[:, 3].sum())} |"
        )
    return "\n".join(rows)


def paper() -> str:
    import os

    report = Path(os.environ.get("DDARM_REPORT", ROOT / "report" / "README.md"))
    if "Generated by `ddarm reproduce --all`" not in report.read_text():
        raise SystemExit(f"{report} is not a report of `ddarm reproduce --all`")
    text = report.read_text().split("\n## ", 1)[0]  # the table of results, not the sections after it
    rows = [line for line in text.splitlines() if line.startswith("|")]
    return "\n".join(rows)


def _cpu(cpu: dict[str, float]) -> str:
    """CPU s per simulated s of each process; one process per servo as a range."""
    servos = [v for k, v in cpu.items() if k.startswith("servo_joint_")]
    parts = [f"{k} {v:.2f}" for k, v in sorted(cpu.items(), key=lambda kv: -kv[1]) if not k.startswith("servo_joint_")]
    if servos:
        low, high = f"{min(servos):.2f}", f"{max(servos):.2f}"
        parts.append(f"each of {len(servos)} servos {low if low == high else f'{low}-{high}'}")
    return ", ".join(parts)


def bench() -> str:
    """The speed table from the rows ``tests/bench/bench_graph.py --json`` wrote."""
    import json
    import os

    path = Path(os.environ.get("DDARM_BENCH", ROOT / "tests" / "bench" / "bench.json"))
    rows = json.loads(path.read_text())
    sim, py = rows["simulate"], rows["simulate_python"]
    out = [
        "| row | x real time | target | per-tick wall p50 / p99 | CPU s per simulated s |",
        "|---|---|---|---|---|",
        f"| bare Pinocchio loop (aba + PD, semi-implicit Euler): the floor | {rows['floor_euler']['rtf']:.3g} "
        "| - | - | - |",
        f"| the same loop with the plant's integrator (RK4: 4 aba per tick) | {rows['floor_rk4']['rtf']:.3g} "
        "| - | - | - |",
        f"| the RK4 loop compiled (C++ over the same `aba`): the compiled floor | "
        f"{rows['floor_compiled_rk4']['rtf']:.3g} | - | - | - |",
        f"| `ddarm simulate` (the compiled core) | {sim['rtf']:.3g} ({sim['of_floor_compiled_rk4']:.2f} of the "
        f"compiled floor, {sim['of_floor_euler']:.2f} of the floor) | 0.5 of the compiled floor, 0.3 of the floor | "
        f"a tick {sim['tick_us']:.1f} us; `Plant.step` called from Python {sim['plant_step_us']:.1f} us | - |",
        f"| `ddarm simulate`, the Python core (`DDARM_CORE=python`) | {py['rtf']:.3g} | - | a tick "
        f"{py['tick_us']:.0f} us, of which `Plant.step` {py['plant_step_us']:.0f} us | - |",
    ]
    out += [
        f"| the lockstep exchange of a tick over DDS, two processes, no work: the middleware floor | "
        f"{rows['floor_middleware']['rtf']:.3g} | - | - | - |",
        f"| the same through the container's hand-over, one process: the in-process floor | "
        f"{rows['floor_in_process']['rtf']:.3g} | - | - | - |",
        _realtime_row(
            "the same two processes on the wall clock, no work: the realtime floor",
            "period 1 ms",
            rows["floor_realtime"],
        ),
    ]
    layouts = (
        ("container", "every node in one process"),
        ("composed", "six servos composed, the default"),
        ("separate", "one process per node"),
    )
    for layout, what in layouts:
        r = rows[f"graph_{layout}"]
        euler = f", {r['of_floor_euler']:.3f} of the Euler floor" if layout == "container" else ""
        target = f"{r['target_of_floor']:g} of its floor" + (", 0.05 of the Euler floor" if euler else "")
        out.append(
            f"| graph, {what} (`--layout {layout}`) | {r['rtf']:.3g} ({r['of_floor']:.2f} of its floor{euler}) | "
            f"{target} | {r['p50_ms']:.2f} / {r['p99_ms']:.2f} ms | {_cpu(r['cpu_per_sim_s'])} |"
        )
    for key, what, target in (
        ("graph_realtime_composed", "`--realtime`, composed", ">= 95 % fresh"),
        ("graph_realtime_container", "`--realtime --layout container`, an external controller", ">= 99 % fresh"),
        ("graph_realtime_container_own", "`--realtime`, its default layout: the container, DDArm's servos", "-"),
    ):
        out.append(
            _realtime_row(
                f"graph on the wall clock ({what})", f"period 1 ms{', ' + target if target != '-' else ''}", rows[key]
            )
        )
    sw = rows["sweep_throughput"]
    out.append(
        f"| `ddarm sweep`, {sw['trials']} trials of a 20 s run: 2 local workers against 1 | "
        f"{sw['speedup']:.2f} x the trials per s ({sw['per_s_2']:.2f} against {sw['per_s_1']:.2f}) | "
        "1.6 (0.8 per worker) | - | - |"
    )
    graphs = [rows[f"graph_{layout}"] for layout, _ in layouts]
    per_tick = [r["messages_per_tick"] for r in graphs]
    resends = [r["resends"] for r in graphs]
    complete = all(r["bag_complete"] for r in graphs)
    out += [
        "",
        f"Measured with `--seconds {rows['seconds']:g} --runs {rows['runs']}` on {rows['machine']}. "
        f"Graph rows: {min(per_tick):.1f}-{max(per_tick):.1f} recorded messages per tick, "
        f"{min(resends)}-{max(resends)} re-sends, "
        + ("every tick in the bag." if complete else "NOT every tick in the bag."),
    ]
    return "\n".join(out)


def _realtime_row(what: str, target: str, rt: dict) -> str:
    """A row on the wall clock: its periods' spread (the graph's rows) and its commands' freshness."""
    wall = f"{rt['p50_ms']:.2f} / {rt['p99_ms']:.2f} ms" if "p50_ms" in rt else "-"
    return (
        f"| {what} | - | {target} | {wall} | commands fresh {rt['fresh']} "
        f"({100 * rt['fresh_fraction']:.1f} %), stale {rt['stale']}, missing {rt['missing']} (joint-ticks); "
        f"age p50 {rt['age_p50_ms']:.2f} ms, p99 {rt['age_p99_ms']:.2f} ms; CPU s per s: {_cpu(rt['cpu_per_sim_s'])} |"
    )


TABLES: dict[str, tuple[Path, Callable[[], str]]] = {
    "parameters": (ROOT / "ddarm_sim" / "README.md", parameters),
    "gains": (ROOT / "ddarm_control" / "README.md", gains),
    "steps": (ROOT / "ddarm_control" / "README.md", steps),
    "speed": (ROOT / "ddarm_control" / "README.md", speed),
    "paper": (ROOT / "ddarm_sim" / "ddarm_sim" / "experiments" / "README.md", paper),
    "bench": (ROOT / "tests" / "bench" / "README.md", bench),
}


def markers(name: str) -> tuple[str, str]:
    return f"<!-- {name}:begin -->", f"<!-- {name}:end -->"


def documented(name: str) -> str:
    """The table as the doc holds it now."""
    begin, end = markers(name)
    return TABLES[name][0].read_text().split(begin, 1)[1].split(end, 1)[0].strip()


def write(name: str, table: str) -> None:
    begin, end = markers(name)
    path = TABLES[name][0]
    head, rest = path.read_text().split(begin, 1)
    path.write_text(head + begin + "\n" + table + "\n" + end + rest.split(end, 1)[1])


def main(argv: list[str]) -> int:
    names = [a for a in argv if not a.startswith("--")] or [n for n in TABLES if n != "paper"]
    for name in names:
        table = TABLES[name][1]()
        if "--write" in argv:
            write(name, table)
            print(f"[doc-tables] {name} -> {TABLES[name][0].relative_to(ROOT)}")
        else:
            print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
