"""Direct against indirect drive (section 4, eqs. 13-17), on the same arm and motors.

The geared arm is ddarm_description.indirect_drive's (ratio r, J_T by eq. 17 at the
typical configuration, transmission friction f_T); both arms get the same control
design (gains.py: Table 4's targets, damping factor 0.95). Three of the paper's claims:

1. damping: the back-EMF damping at the joint is r^2 C (eq. 15), so the open-loop time
   constant T = J / C shrinks although the joint-side inertia grows by r^2 J_T;
2. inertia: with eq. (17), J_total = J_L(theta) + r^2 J_T varies much less with the
   configuration than J_L(theta) alone (eq. 16); the step response designed at the
   typical configuration then changes less when run at others;
3. friction: f_T leaves a dead band |e| < f_T / (K* Kp) around the goal, so the final
   error of repeated steps spreads more (Fig. 14's argument, 7.1).
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from ddarm_description.indirect_drive import direct_drive_arm, indirect_drive_arm, link_inertia
from ddarm_description.params import ArmParams, load_arm_params
from ddarm_sim.analysis.figures import pyplot
from ddarm_sim.analysis.metrics import StepMetrics, step_metrics
from ddarm_sim.experiments.rows import Progress, Row, run_graph
from ddarm_sim.runs.scenario import load_scenario
from ddarm_sim.runs.simulate import simulate

COMPARED_JOINTS = ("joint_1", "joint_4", "joint_6")


@dataclass(frozen=True)
class DriveComparison:
    joint: str
    damping_direct: float  # C at the joint (N m s/rad)
    damping_geared: float  # r^2 C
    time_constant_direct_s: float
    time_constant_geared_s: float


def damping_comparison(params: ArmParams) -> list[DriveComparison]:
    """C and T = J / C at the typical configuration, direct and geared."""
    direct, geared = direct_drive_arm(params), indirect_drive_arm(params)
    q = np.radians(params.indirect_drive.typical_configuration_deg)
    j_l = link_inertia(params, q)
    out = []
    for name in COMPARED_JOINTS:
        i = params.index(name)
        j_g = j_l[i] + geared.reflected_inertia[i]
        out.append(
            DriveComparison(
                name,
                float(direct.back_emf_damping[i]),
                float(geared.back_emf_damping[i]),
                float(j_l[i] / direct.back_emf_damping[i]),
                float(j_g / geared.back_emf_damping[i]),
            )
        )
    return out


def inertia_variation(
    params: ArmParams, theta_2_deg: np.ndarray, joint: str = "joint_1"
) -> tuple[np.ndarray, np.ndarray]:
    """Joint-side inertia over theta_2 (the rest at the typical configuration): direct
    J_L(theta), geared J_L(theta) + r^2 J_T (eq. 16 times r^2)."""
    i = params.index(joint)
    geared = indirect_drive_arm(params)
    q = np.radians(params.indirect_drive.typical_configuration_deg)
    inertias = []
    for th in theta_2_deg:
        qq = q.copy()
        qq[1] = math.radians(th)
        inertias.append(link_inertia(params, qq)[i])
    direct_j = np.array(inertias)
    return direct_j, direct_j + geared.reflected_inertia[i]


def step_at(
    params: ArmParams, arm: str, theta_2_deg: float, step_deg: float = 10.0, duration_s: float = 2.0
) -> tuple[StepMetrics, np.ndarray, np.ndarray]:
    """Joint 1 step from theta_2 = ``theta_2_deg``, gains designed at the typical
    configuration; (metrics, time, normalised response), in-process."""
    q0 = list(params.indirect_drive.typical_configuration_deg)
    q0[1] = float(theta_2_deg)
    data = {
        "name": f"section4_{arm}",
        "description": "section 4 step",
        "arm": arm,
        "duration_s": duration_s,
        "initial_position_deg": q0,
        "reference": [{"type": "step", "joint": "joint_1", "amplitude_deg": step_deg, "start_s": 0.05}],
        "controller": {
            "damping_factor": 0.95,
            "design_configuration_deg": list(params.indirect_drive.typical_configuration_deg),
        },
        "feedforward": {"components": "gravity"},
    }
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "step.yaml"
        path.write_text(yaml.safe_dump(data))
        tape = simulate(load_scenario(path, params), params)
    m = step_metrics(tape, 0, start_s=0.05)
    y = tape.true_position[:, 0]
    return m, tape.time_s, (y - y[0]) / math.radians(step_deg)


# -- the rows of `ddarm reproduce --all` --------------------------------------------
INDIRECT_DRIVE_TRIALS = 50


def report_rows(out: Path, progress: Progress, trials: int = INDIRECT_DRIVE_TRIALS) -> list[Row]:
    """Section 4: the same arm and motors, direct and geared, same control design."""
    from ddarm_sim.experiments.repeatability import run_trials

    plt = pyplot()
    arm = load_arm_params()
    r = arm.indirect_drive.gear_ratio
    exp = f"Sec. 4 direct vs geared (r = {r:g})"
    rows = []
    for c in damping_comparison(arm):
        rows.append(
            Row(
                exp + " eq. 15",
                f"{c.joint} back-EMF damping geared / direct",
                r**2,
                c.damping_geared / c.damping_direct,
                "eq. 15: r^2 C",
            )
        )
        rows.append(
            Row(
                exp + " eq. 15",
                f"{c.joint} open-loop T = J/C direct / geared",
                None,
                c.time_constant_direct_s / c.time_constant_geared_s,
                f"direct {c.time_constant_direct_s * 1e3:.0f} ms, geared {c.time_constant_geared_s * 1e3:.1f} ms",
            )
        )
    theta = np.linspace(0.0, 90.0, 31)
    j_direct, j_geared = inertia_variation(arm, theta)
    typical = arm.indirect_drive.typical_configuration_deg[1]
    j_typ = float(np.interp(typical, theta, j_geared))
    rows.append(
        Row(
            exp + " eq. 16",
            "joint_1 inertia max/min over theta_2 0-90 deg, direct",
            None,
            j_direct.max() / j_direct.min(),
        )
    )
    rows.append(
        Row(
            exp + " eq. 16",
            "joint_1 inertia max/min over theta_2 0-90 deg, geared",
            None,
            j_geared.max() / j_geared.min(),
        )
    )
    rows.append(
        Row(
            exp + " eq. 17",
            "joint_1 constant share of the inertia at theta_typical",
            0.5,
            1.0 - float(np.interp(typical, theta, j_direct)) / j_typ,
            "paper: about 50 %",
        )
    )
    progress.step("section 4: damping and inertia")
    steps = {}
    for name in ("direct_drive", "indirect_drive"):
        for th in (0.0, 45.0, 90.0):
            steps[(name, th)] = step_at(arm, name, th)
    for name in ("direct_drive", "indirect_drive"):
        delays = [steps[(name, th)][0].delay_time_s * 1e3 for th in (0.0, 45.0, 90.0)]
        rows.append(
            Row(
                exp + " eq. 16",
                f"joint_1 step delay at theta_2 0/45/90 deg, {name} (ms)",
                None,
                delays[1],
                f"{delays[0]:.0f} / {delays[1]:.0f} / {delays[2]:.0f} ms: spread "
                f"{(max(delays) - min(delays)) / delays[1]:.0%} of the 45 deg value",
            )
        )
    progress.step("section 4: steps across configurations (in-process)")
    tape = run_graph("indirect_drive_step_joint_1", out)
    graph_delay = step_metrics(tape, 0, start_s=0.05).delay_time_s
    rows.append(
        Row(
            exp,
            "joint_1 geared step delay through the graph (ms)",
            None,
            graph_delay * 1e3,
            f"in-process: {steps[('indirect_drive', 45.0)][0].delay_time_s * 1e3:.1f} ms",
        )
    )
    progress.step("section 4: geared step through the graph")
    results = {
        name: run_trials(arm, "joint_4", False, trials, workers=2, arm=name)
        for name in ("direct_drive", "indirect_drive")
    }
    for name, res in results.items():
        rows.append(
            Row(
                exp + " 7.1",
                f"joint_4 final error mean, {name}, {trials} trials (deg)",
                None,
                res.mean_deg,
                "f_T leaves a dead band f_T/(K* Kp) around the goal" if name == "indirect_drive" else "",
            )
        )
        rows.append(
            Row(
                exp + " 7.1",
                f"joint_4 final error SD, {name}, {trials} trials (deg)",
                None,
                res.sd_deg,
                "the model's f_T is the same every trial: a reproducible offset, not a spread"
                if name == "indirect_drive"
                else "",
            )
        )
    progress.step(f"section 4: repeatability joint_4 ({trials} trials each)")
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    axes[0].plot(theta, j_direct / np.interp(typical, theta, j_direct), label="direct: J_L(theta)")
    axes[0].plot(theta, j_geared / j_typ, label=f"geared: J_L(theta) + r^2 J_T, r = {r:g}")
    axes[0].set_xlabel("theta_2 (deg)")
    axes[0].set_ylabel("joint 1 inertia / value at theta_typical")
    axes[0].set_title("eq. 16-17: inertia seen by joint 1")
    axes[0].legend(fontsize=8)
    for (name, th), (_m, t, y) in steps.items():
        axes[1].plot(
            t,
            np.degrees(y * math.radians(10.0)),
            ("-" if name == "direct_drive" else "--"),
            label=f"{name}, theta_2 = {th:g}",
        )
    axes[1].set_xlabel("time (s)")
    axes[1].set_ylabel("joint 1 (deg from start)")
    axes[1].set_title("10 deg step, gains designed at 45 deg")
    axes[1].legend(fontsize=7)
    for name, res in results.items():
        axes[2].hist(
            res.errors_deg, bins=20, alpha=0.7, label=f"{name}: mean {res.mean_deg:.3f}, SD {res.sd_deg:.4f} deg"
        )
    axes[2].set_xlabel("joint 4 final error (deg, external encoder)")
    axes[2].set_title(f"repeatability, {trials} trials each")
    axes[2].legend(fontsize=8)
    fig.suptitle("Section 4: direct against indirect drive (same arm, motors and control design)")
    fig.tight_layout()
    fig.savefig(out / "sec4_direct_vs_indirect.png", dpi=90)
    plt.close(fig)
    return rows
