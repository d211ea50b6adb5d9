"""The shipped sweeps that question the paper (ddarm_sim/scenarios/sweeps/), as
``ddarm reproduce --all`` runs them: each on the local Dask cluster, its table, plots
and report under the report's sweeps/, and one row of the report per point of its
headline metric, beside the paper's figure where the paper has one.

- friction_offset_joint_{1,4,6}: the data file's Coulomb friction (an ASSUMPTION: 1 % of
  peak torque) scaled from none to twice under each Fig. 9 step: how much of the step's
  final error is the friction's (the arm sticks before the target), set beside the
  offsets the paper measured (Fig. 14).
- inertia_error_joint_{1,4,6}: the links a joint moves 10 % lighter or heavier than the
  file in the plant only, the servo's gains and the feedforward keeping the file's values
  (Table 4's identification off by that much): the delay time against the paper's.
- inertia_error_feedforward_joint_4: Fig. 12 (d) with links 4-6 10 % off in the plant
  only: the RMS tracking error the feedforward's model error leaves.
- payload_model_joint_4: Fig. 12 (d) with a 5 kg payload the feedforward models 10 % off.
"""

from __future__ import annotations

import csv
from pathlib import Path

from ddarm_sim.experiments.rows import Progress, Row
from ddarm_sim.runs.scenario import scenario_dir
from ddarm_sim.sweeps.spec import load_sweep
from ddarm_sim.sweeps.sweep import sweep

#: (sweep, its headline metric)
SHIPPED = (
    *((f"friction_offset_joint_{j}", "steady_state_error_deg") for j in (1, 4, 6)),
    *((f"inertia_error_joint_{j}", "delay_time_ms") for j in (1, 4, 6)),
    ("inertia_error_feedforward_joint_4", "rms_error_deg"),
    ("payload_model_joint_4", "rms_error_deg"),
)


def sweeps_dir() -> Path:
    """The shipped sweeps: beside the shipped scenarios."""
    return scenario_dir() / "sweeps"


def report_rows(out: Path, progress: Progress) -> list[Row]:
    from ddarm_description.params import load_arm_params

    results = load_arm_params().results.step_delay_time_s
    delay_ms = {j: 1000 * v for j, v in zip(results.joints, results.values)}
    rows: list[Row] = []
    for name, metric in SHIPPED:
        path = sweeps_dir() / f"{name}.yaml"
        spec = load_sweep(path)
        done = sweep(path, out / "sweeps" / name, workers=2)
        progress.step(f"sweep {name}")
        axis = spec.axes[-1].name
        with open(done.table) as f:
            for r in csv.DictReader(f):
                paper = delay_ms.get(r["joint"]) if metric == "delay_time_ms" else None
                value = float(r[metric]) if r[metric] else None
                rows.append(
                    Row(f"sweep {name}", f"{r['joint']} {metric} at {axis} = {r[axis]}", paper, value, _note(name))
                )
    return rows


def _note(name: str) -> str:
    if name.startswith("friction_offset"):
        return "x the data file's Coulomb friction (an assumption); 0: no friction"
    if name.startswith("inertia_error"):  # (the feedforward's sweep too)
        return "x the moved links' mass and inertia in the plant only; servo and feedforward: the file's"
    return "feedforward's payload model (kg), 5 kg in the hand"


def report_section(out: Path) -> list[str]:
    """The report's lines on the sweeps: what the friction sweeps say of the steps' final
    errors beside the paper's Fig. 14 offsets, then each sweep's report and plots
    (relative to ``out``)."""
    from ddarm_description.params import load_arm_params

    lines = ["", "## Sweeps that question the paper", ""]
    errors = []
    for j in (1, 4, 6):
        with open(out / "sweeps" / f"friction_offset_joint_{j}" / "results.csv") as f:
            by_factor = {float(r[next(iter(r))]): float(r["steady_state_error_deg"]) for r in csv.DictReader(f)}
        errors.append(f"joint {j} {by_factor[1.0]:.3g} deg with it, {by_factor[0.0]:.3g} deg without")
    fig14 = load_arm_params().results.repeatability_deg
    lines += [
        "The final error of each Fig. 9 step at the end of its run under the data file's Coulomb friction "
        f"(1 % of peak torque, an assumption) and without any: {'; '.join(errors)} (the "
        "tables below give twice and half the friction too). The paper reports no final error "
        "for Fig. 9, so these are the model's, not findings to set beside the paper's; the "
        "offsets the paper measured are Fig. 14's repeated steps: joint 1 "
        f"{fig14.joint_1_offset_uncompensated:g} deg without the lag compensator, "
        f"{fig14.joint_1_offset_compensated:g} deg with it (standard deviations: joint 1 "
        f"{fig14.joint_1_sd_compensated:g}, joint 4 {fig14.joint_4_sd:g}, joint 6 "
        f"{fig14.joint_6_sd:g} deg), which the repeatability rows above set DDArm beside.",
        "",
    ]
    for name, metric in SHIPPED:
        where = out / "sweeps" / name
        lines.append(f"- [{name}](sweeps/{name}/report.md): " + load_sweep(sweeps_dir() / f"{name}.yaml").description)
        lines += [f"  ![{p.stem}](sweeps/{name}/{p.name})" for p in sorted(where.glob(f"{metric}_vs_*.png"))]
    return lines
