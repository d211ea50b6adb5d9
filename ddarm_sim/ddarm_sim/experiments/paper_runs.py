"""The paper's experiments run through the node graph: the step responses of Fig. 9 (5.2),
the feedforward cases of Fig. 12 (6.2), the speed limit of Fig. 10 (5.3) and the two
joints of Fig. 13, each launched, recorded and analysed, with their figures."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ddarm_description.params import load_arm_params
from ddarm_sim.analysis.figures import pyplot
from ddarm_sim.analysis.metrics import step_metrics, tracking_metrics
from ddarm_sim.experiments.rows import Progress, Row, run_graph
from ddarm_sim.runs.scenario import find_scenario, load_scenario

#: Fig. 9's panels with the damping 5.2 states for each (the scenarios give the values
#: and their reasons): (a) joint 1 overdamped, (b) joint 4 underdamped, (c) joint 6
#: critically damped
PANELS = {
    1: ("fig9_joint_1_overdamped", "(a) overdamped"),
    4: ("fig9_joint_4_underdamped", "(b) underdamped"),
    6: ("fig9_joint_6_critical", "(c) critically damped"),
}


def steps(out: Path, progress: Progress) -> tuple[list[Row], dict]:
    """Fig. 9 twice: each panel with its stated damping (PANELS), and all three with the
    one design damping 0.95 (the step_joint_<i> scenarios). The delay depends on tau
    and zeta only (the inertia cancels in the design, gains.py)."""
    arm = load_arm_params()
    paper = dict(zip(arm.results.step_delay_time_s.joints, arm.results.step_delay_time_s.values))
    conclusion = {"joint_1": "conclusion: about 350 ms", "joint_6": "conclusion: under 60 ms"}
    rows, tapes = [], {}
    for j in (1, 4, 6):
        name = f"joint_{j}"
        for scenario, label in ((PANELS[j][0], f"Fig. 9 {PANELS[j][1]}"), (f"step_joint_{j}", "Fig. 9, zeta 0.95")):
            tape = run_graph(scenario, out)
            progress.step(scenario)
            zeta = load_scenario(find_scenario(scenario)).controller.damping_for(name)
            m = step_metrics(tape, j - 1, start_s=0.05)
            tapes[(j, scenario)] = (tape, zeta, label)
            rows.append(
                Row(
                    label,
                    f"{name} delay time (ms)",
                    paper[name] * 1e3,
                    m.delay_time_s * 1e3,
                    "; ".join(x for x in (f"zeta {zeta:g}", conclusion.get(name, "")) if x),
                )
            )
            rows.append(Row(label, f"{name} settling time to 5 % (ms)", None, m.settling_time_s * 1e3))
            rows.append(Row(label, f"{name} overshoot (%)", None, m.overshoot_fraction * 100, f"zeta {zeta:g}"))
    return rows, tapes


FF_CASES = ("none", "gravity", "gravity_damping_coulomb", "full")


def feedforward(out: Path, progress: Progress) -> tuple[list[Row], dict]:
    rows, tapes = [], {}
    qualitative = {
        "none": "(a) offset, phase lag, reduced amplitude",
        "gravity": "(b) offset gone",
        "gravity_damping_coulomb": "(c) phase lag largely gone",
        "full": "(d) coincides with the reference",
    }
    for case in FF_CASES:
        tape = run_graph(f"feedforward_joint_4_{case}", out)
        progress.step(f"feedforward_joint_4_{case}")
        tapes[case] = tape
        m = tracking_metrics(tape, 3, from_s=1.0, frequency_hz=1.0)
        assert m.offset_rad is not None and m.phase_lag_rad is not None  # a sinusoid's: both given
        for q, v in (
            ("RMS error (deg)", math.degrees(m.rms_error_rad)),
            ("offset (deg)", math.degrees(m.offset_rad)),
            ("amplitude ratio", m.amplitude_ratio),
            ("phase lag (deg)", math.degrees(m.phase_lag_rad)),
        ):
            rows.append(
                Row(
                    f"Fig. 12 feedforward {case}",
                    f"joint_4 {q}",
                    None,
                    v,
                    f"paper: {qualitative[case]} (no number printed)",
                )
            )
    return rows, tapes


def figure_steps(tapes: dict, path: Path) -> Path:
    """One panel per joint: the response with the panel's stated damping (solid) and with
    the design damping 0.95 (dashed), and the reference."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for ax, j in zip(axes, (1, 4, 6)):
        runs = [v for (jj, _), v in sorted(tapes.items()) if jj == j]
        for (tape, zeta, _label), style in zip(runs, ("-", "--")):
            base = tape.reference_position[0, j - 1]
            ax.plot(tape.time_s, np.degrees(tape.true_position[:, j - 1] - base), style, label=f"zeta {zeta:g}")
        tape = runs[0][0]
        ax.plot(
            tape.time_s,
            np.degrees(tape.reference_position[:, j - 1] - tape.reference_position[0, j - 1]),
            ":",
            color="k",
            label="reference",
        )
        ax.set_title(f"joint {j}: {runs[0][2].removeprefix('Fig. 9 ')}")
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("position change (deg)")
    fig.suptitle("Fig. 9: 10 deg step responses (through the ROS graph), each panel's stated damping and 0.95")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def figure_feedforward(tapes: dict, path: Path) -> Path:
    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), sharex=True, sharey=True)
    for ax, case, label in zip(
        axes.ravel(), FF_CASES, ("(a) none", "(b) gravity", "(c) + damping, Coulomb", "(d) full")
    ):
        tape = tapes[case]
        ax.plot(tape.time_s, np.degrees(tape.reference_position[:, 3]), "k-.", lw=1, label="reference")
        ax.plot(tape.time_s, np.degrees(tape.true_position[:, 3]), lw=1.3, label="joint 4")
        ax.set_title(label)
        ax.grid(alpha=0.3)
    axes[0, 0].legend()
    for ax in axes[1]:
        ax.set_xlabel("time (s)")
    for ax in axes[:, 0]:
        ax.set_ylabel("joint 4 position (deg)")
    fig.suptitle("Fig. 12: feedforward compensation, joint 4 (through the ROS graph)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def speed_limit(out: Path, progress: Progress) -> list[Row]:
    arm = load_arm_params()
    rows = []
    for j in (4, 6):
        for mode in ("brake", "no_brake"):
            tape = run_graph(f"large_step_joint_{j}_{mode}", out)
            progress.step(f"large_step_joint_{j}_{mode}")
            m = step_metrics(tape, j - 1, start_s=0.05)
            limit = arm.joints[j - 1].speed_limit_deg_s
            rows.append(
                Row(
                    "Fig. 10 speed limit (5.3)",
                    f"joint_{j} {mode} peak speed (deg/s)",
                    limit if mode == "brake" else None,
                    math.degrees(m.peak_speed_rad_s),
                    "paper: the limit" if mode == "brake" else "paper: overshoots",
                )
            )
            rows.append(
                Row(
                    "Fig. 10 speed limit (5.3)", f"joint_{j} {mode} overshoot (%)", None, m.overshoot_fraction * 100, ""
                )
            )
    return rows


def two_joints(out: Path, progress: Progress) -> list[Row]:
    rows = []
    for case in ("none", "full"):
        tape = run_graph(f"two_joints_4_6_{case}", out)
        progress.step(f"two_joints_4_6_{case}")
        for j in (4, 6):
            m = tracking_metrics(tape, j - 1, from_s=1.0)
            rows.append(
                Row(
                    f"Fig. 13 two joints, feedforward {case}",
                    f"joint_{j} RMS error (deg)",
                    None,
                    math.degrees(m.rms_error_rad),
                    "paper: interaction without, none with full",
                )
            )
    return rows
