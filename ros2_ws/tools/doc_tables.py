"""The docs' generated tables, each made from the current code.

    python ros2_ws/tools/doc_tables.py [--write] [NAME ...]     (make doc-tables)

Each table lives in a doc between the markers ``<!-- NAME:begin -->`` and
``<!-- NAME:end -->``; without ``--write`` the tables are printed. Tables:
  parameters  ddarm_sim/README.md       every node's parameters (PARAMETERS of each node)
  gains       ddarm_control/README.md   the servo gains at the experiments' configuration
  steps       ddarm_control/README.md   the 10 deg steps of Fig. 9 (``ddarm simulate``)
tests/test_foundation.py checks that each documented table is the generated one.
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Callable

ROOT = Path(__file__).resolve().parents[2]


def nodes() -> list[tuple[str, list]]:
    from ddarm_control.nodes import feedforward_node, servo_node, trajectory_node
    from ddarm_sim.nodes import plant_node, recorder_node
    return [("plant (ddarm_sim plant)", plant_node.PARAMETERS),
            ("servo_joint_i (ddarm_control servo / servos)", servo_node.PARAMETERS),
            ("feedforward (ddarm_control feedforward)", feedforward_node.PARAMETERS),
            ("trajectory (ddarm_control trajectory)", trajectory_node.PARAMETERS),
            ("recorder (ddarm_sim recorder)", recorder_node.PARAMETERS)]


def parameters() -> str:
    rows = ["| node (executable) | parameter | default | unit | bounds / choices | description |",
            "|---|---|---|---|---|---|"]
    for node, params in nodes():
        for p in params:
            bounds = (", ".join(p.choices) if p.choices else
                      f"[{p.low:g}, {p.high:g}]" if p.low is not None else "")
            default = [x for x in p.default if x] if isinstance(p.default, list) and p.default == [""] else p.default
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
    rows = [f"At the experiments' configuration (theta_2 = {s.initial_position_deg[1]:g} deg), damping "
            f"factor {s.controller.damping_factor:g}:", "",
            "| joint | J_ii (kg m^2) | tau under feedback (ms) | Kv (V s/rad) | Kp (V/rad) | omega_n (rad/s) |",
            "|---|---|---|---|---|---|"]
    for name, g in zip(arm.joint_names, design_gains(arm, s.q_design, s.controller.damping_factor)):
        source = "Table 4" if name in listed else "rule"
        rows.append(f"| {name} | {g.inertia_kg_m2:.4g} | {g.feedback_time_constant_s * 1e3:.1f} ({source}) | "
                    f"{g.kv_v_s_per_rad:.4g} | {g.kp_v_per_rad:.4g} | {g.natural_frequency_rad_s:.3g} |")
    return "\n".join(rows)


def steps() -> str:
    from ddarm_description.params import load_arm_params
    from ddarm_sim.analysis.metrics import step_metrics
    from ddarm_sim.runs.scenario import find_scenario, load_scenario
    from ddarm_sim.runs.simulate import simulate
    arm = load_arm_params()
    paper = dict(zip(arm.results.step_delay_time_s.joints, arm.results.step_delay_time_s.values))
    rows = ["| joint | delay time DDArm | paper (5.2) | settling (5 %) | overshoot |", "|---|---|---|---|---|"]
    for name in paper:
        s = load_scenario(find_scenario(f"step_{name}"))
        seg = s.reference[0]
        m = step_metrics(simulate(s), arm.index(name), start_s=seg.start_s)
        rows.append(f"| {name} | {m.delay_time_s * 1e3:.1f} ms | {paper[name] * 1e3:.0f} ms | "
                    f"{m.settling_time_s * 1e3:.0f} ms | {max(m.overshoot_fraction, 0.0) * 100:.1f} % |")
    return "\n".join(rows)


TABLES: dict[str, tuple[Path, Callable[[], str]]] = {
    "parameters": (ROOT / "ddarm_sim" / "README.md", parameters),
    "gains": (ROOT / "ddarm_control" / "README.md", gains),
    "steps": (ROOT / "ddarm_control" / "README.md", steps),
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
    names = [a for a in argv if not a.startswith("--")] or list(TABLES)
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
