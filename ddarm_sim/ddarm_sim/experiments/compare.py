"""``ddarm compare``: one scenario under several controllers, side by side.

Each controller drives every joint (``paper`` is the scenario as written: the paper's
servo nodes and its feedforward; any other name or class path replaces them through the
controller interface) in ``simulate``, which is bit-identical to the graph. One report:
the metrics of each moving joint with a column per controller, how far each held joint
was pushed off its reference, and figures overlaying the responses (position against the
reference, tracking error, voltage).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ddarm_sim.analysis.figures import pyplot
from ddarm_sim.analysis.metrics import moving_joints
from ddarm_sim.analysis.report import STEP_METRICS_NOTE, format_cell, held_rows, report_rows, write_metrics
from ddarm_sim.analysis.tape import Tape
from ddarm_sim.runs.scenario import ControllerChoice, Scenario, check_controllers
from ddarm_sim.runs.simulate import simulate

PAPER = "paper"


def with_controller(scenario: Scenario, class_path: str) -> Scenario:
    """The scenario with every joint driven by ``class_path`` (``paper``: as written)."""
    if class_path == PAPER:
        return scenario
    from ddarm_description.params import load_arm_params

    joints = tuple(load_arm_params().joint_names)
    changed = dataclasses.replace(scenario, controllers=(ControllerChoice(class_path, joints),))
    check_controllers(changed, load_arm_params(), f"--controllers {class_path}")
    return changed


def compare(scenario: Scenario, controllers: list[str], out_dir: Path, progress=print) -> Path:
    runs = {name: with_controller(scenario, name) for name in controllers}  # every name checked first
    tapes: dict[str, Tape] = {}
    for name, run in runs.items():
        progress(f"[compare] {scenario.name} with {name}")
        tapes[name] = simulate(run)
    out_dir.mkdir(parents=True, exist_ok=True)
    figure = overlay_figure(tapes, out_dir / "figures" / "compare.png", scenario.name)
    rows = {name: dict(report_rows(tape, scenario)) for name, tape in tapes.items()}
    held = {name: dict(held_rows(tape)) for name, tape in tapes.items()}
    first = rows[controllers[0]]
    lines = [
        f"# DDArm compare: {scenario.name}",
        "",
        scenario.description.strip(),
        "",
        f"Controllers: {', '.join(controllers)} (each drives every joint; `ddarm compare`, "
        f"in-process, the same bits as the graph).",
        "",
    ]
    for joint in first:
        lines += [
            f"## {joint}",
            "",
            "| metric | " + " | ".join(controllers) + " |",
            "|---|" + "---|" * len(controllers),
        ]
        for metric in first[joint]:
            values = [rows[c].get(joint, {}).get(metric, float("nan")) for c in controllers]
            lines.append(f"| {metric} | " + " | ".join(format_cell(v) for v in values) + " |")
        lines.append("")
    still = held[controllers[0]]
    if still:
        lines += [
            "## Held joints",
            "",
            "Their reference holds still; how far the run pushed each off it.",
            "",
            "| joint | metric | " + " | ".join(controllers) + " |",
            "|---|---|" + "---|" * len(controllers),
        ]
        for joint, metrics in still.items():
            for metric in metrics:
                values = [held[c][joint][metric] for c in controllers]
                lines.append(f"| {joint} | {metric} | " + " | ".join(format_cell(v) for v in values) + " |")
        lines.append("")
    lines += ["## Figures", f"![compare](figures/{figure.name})", ""]
    if any("settled" in m for r in rows.values() for m in r.values()):
        lines[7:7] = [STEP_METRICS_NOTE, ""]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines))
    write_metrics({c: {**rows[c], **held[c]} for c in controllers}, out_dir, ("controller", "joint"))
    return path


def overlay_figure(tapes: dict[str, Tape], path: Path, title: str) -> Path:
    plt = pyplot()
    any_tape = next(iter(tapes.values()))
    joints = moving_joints(any_tape) or [0]
    rows = [
        ("position (deg)", lambda t, j: np.degrees(t.true_position[:, j])),
        ("error (deg)", lambda t, j: np.degrees(t.reference_position[:, j] - t.true_position[:, j])),
        ("voltage u (V)", lambda t, j: t.voltage[:, j]),
    ]
    fig, axes = plt.subplots(len(rows), len(joints), figsize=(5 * len(joints), 8), sharex=True, squeeze=False)
    for c, j in enumerate(joints):
        for r, (label, f) in enumerate(rows):
            ax = axes[r, c]
            if r == 0:
                ax.plot(
                    any_tape.time_s,
                    np.degrees(any_tape.reference_position[:, j]),
                    "--",
                    color="k",
                    lw=1.0,
                    label="reference",
                )
            for name, tape in tapes.items():
                ax.plot(tape.time_s, f(tape, j), lw=1.1, label=name)
            ax.grid(alpha=0.3)
            if c == 0:
                ax.set_ylabel(label)
            if r == 0:
                ax.set_title(any_tape.joint_names[j])
                ax.legend(fontsize=8)
        axes[-1, c].set_xlabel("simulated time (s)")
    fig.suptitle(f"{title}: {', '.join(tapes)}")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
