"""The table of node parameters in ddarm_sim/README.md, generated from each node's
PARAMETERS.

    python ros2_ws/tools/parameter_table.py [--write]     (make readme-params)

Prints the table; ``--write`` replaces it in ddarm_sim/README.md between the markers
``<!-- parameters:begin -->`` and ``<!-- parameters:end -->``. tests/test_foundation.py
checks that the documented table is the generated one.
"""
from __future__ import annotations

import sys
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "ddarm_sim" / "README.md"
BEGIN, END = "<!-- parameters:begin -->", "<!-- parameters:end -->"


def nodes() -> list[tuple[str, list]]:
    from ddarm_control.nodes import feedforward_node, servo_node, trajectory_node
    from ddarm_sim.nodes import plant_node, recorder_node
    return [("plant (ddarm_sim plant)", plant_node.PARAMETERS),
            ("servo_joint_i (ddarm_control servo / servos)", servo_node.PARAMETERS),
            ("feedforward (ddarm_control feedforward)", feedforward_node.PARAMETERS),
            ("trajectory (ddarm_control trajectory)", trajectory_node.PARAMETERS),
            ("recorder (ddarm_sim recorder)", recorder_node.PARAMETERS)]


def table() -> str:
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


def readme_table(readme: str) -> str:
    return readme.split(BEGIN, 1)[1].split(END, 1)[0].strip()


def main() -> int:
    generated = table()
    if "--write" in sys.argv[1:]:
        text = README.read_text()
        head, rest = text.split(BEGIN, 1)
        README.write_text(head + BEGIN + "\n" + generated + "\n" + END + rest.split(END, 1)[1])
    else:
        print(generated)
    return 0


if __name__ == "__main__":
    sys.exit(main())
