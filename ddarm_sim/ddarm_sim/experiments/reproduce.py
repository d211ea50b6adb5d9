"""``ddarm reproduce``: the paper's experiments, and a report beside the paper's numbers.

Default subset (fast): step responses of joints 1, 4, 6 (Fig. 9) and joint 4's
feedforward cases (Fig. 12), each launched through the node graph, recorded and
analysed. ``--all`` adds the speed limit (Fig. 10) and two-joint feedforward
(Fig. 13) through the graph, and, in-process on the same Plant: the frequency
responses and fits of Table 4 (Figs. 4-6) and the servo stiffness of Table 5.
--all also runs the slow-speed ramp of Fig. 8, the repeatability trials of Fig. 14
(200 per joint and case) and section 4's direct- against indirect-drive comparison
(experiments/indirect_drive.py) in-process.
Writes ``report/README.md`` (experiment, quantity, paper, DDArm, ratio, note), one
PNG per paper figure and an animation of the arm (Fig. 12 (d), from the run's /tf).
"""

from __future__ import annotations

import math
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ddarm_description.model import Arm
from ddarm_description.params import load_arm_params
from ddarm_sim.analysis.figures import pyplot
from ddarm_sim.analysis.metrics import step_metrics, tracking_metrics
from ddarm_sim.analysis.report import bag_to_tape, write_report
from ddarm_sim.analysis.tape import Tape
from ddarm_sim.plant.plant import PlantConfig
from ddarm_sim.recording.tick_coverage import MISSING
from ddarm_sim.runs.launch import Launcher
from ddarm_sim.runs.scenario import find_scenario, load_scenario


@dataclass
class Row:
    experiment: str
    quantity: str
    paper: float | None
    ddarm: float | None
    note: str = ""

    def cells(self) -> list[str]:
        def fmt(x) -> str:
            return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.4g}"

        ratio = (self.ddarm / self.paper) if (self.paper and self.ddarm is not None) else None
        note = self.note
        if ratio is not None and abs(ratio - 1) > 0.2 and not note:
            note = "difference > 20 %: see the README's discussion"
        return [self.experiment, self.quantity, fmt(self.paper), fmt(self.ddarm), fmt(ratio), note]


class Progress:
    def __init__(self, total: int, out=sys.stdout) -> None:
        self.total, self.done, self.out, self.t0 = total, 0, out, time.monotonic()

    def step(self, label: str) -> None:
        self.done += 1
        bar = "#" * int(30 * self.done / self.total)
        print(
            f"[reproduce] [{bar:<30s}] {self.done}/{self.total} {label} ({time.monotonic() - self.t0:.0f} s)",
            file=self.out,
            flush=True,
        )


def run_graph(name: str, out: Path, report: bool = True) -> Tape:
    """Launch a shipped scenario through the graph, record, analyse (``report``: the run's
    own report and figures beside its bag); the recorded tape."""
    path = find_scenario(name)
    run_dir = out / "runs" / name
    if run_dir.exists():  # a previous reproduce's run: replaced (a bag is never overwritten)
        shutil.rmtree(run_dir)
    # every node in one process: the fastest layout, bit-identical to the others (tested)
    result = Launcher(path, run_dir, layout="container", quiet=True, out=open("/dev/null", "w")).run()
    if result.exit_code != 0:
        raise RuntimeError(f"scenario {name}: node {result.failed_node} failed; logs in {out / 'runs' / name}")
    if result.recorder_coverage.startswith(MISSING):  # a result from a bag with holes is not one
        raise RuntimeError(f"scenario {name}: {result.recorder_coverage}; logs in {out / 'runs' / name}")
    tape = bag_to_tape(result.bag)
    if report:
        write_report(tape, result.bag.parent, f"DDArm run: {name}", load_scenario(path))
    return tape


#: frames per second of simulated time of the report's animations (a 3 s run: 30 frames)
ANIMATION_FPS = 10.0


def animate_run(out: Path, name: str, title: str) -> Path:
    """The arm of a launched run, from its bag's /tf, as ``<name>_arm.gif``."""
    from ddarm_sim.analysis.animation import animate, frames_from_bag

    frames = frames_from_bag(out / "runs" / name / "bag", fps=ANIMATION_FPS)
    return animate(frames, out / f"{name}_arm.gif", fps=ANIMATION_FPS, title=title)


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


def identification(out: Path, progress: Progress) -> list[Row]:
    from ddarm_control.gains import design_gains
    from ddarm_sim.experiments.identification import fit_first_order, measure_response

    plt = pyplot()
    arm = load_arm_params()
    ident = arm.identification
    freqs = np.geomspace(0.2, 20.0, 8)
    rows = []
    fig, axes = plt.subplots(2, 3, figsize=(14, 6.5))
    cases = [(0, 0.0), (0, 45.0), (0, 90.0), (3, 0.0), (5, 0.0)]
    # Kv designed once, at the experiment's configuration (joint 1: Table 4's theta_2), and
    # held at the other configurations as the paper's one circuit was: Fig. 4 then shows
    # how the response under feedback changes with the configuration
    designed = design_gains(arm, Arm.of(arm).table_4_configuration)
    colors = {0.0: "tab:blue", 45.0: "tab:orange", 90.0: "tab:green"}
    for j, t2 in cases:
        q = np.zeros(6)
        q[1] = math.radians(t2)
        g = designed[j] if j == 0 else design_gains(arm, q)[j]
        open_fr = measure_response(arm, j, q, freqs, 0.3 * arm.input_limit[j])
        fb_fr = measure_response(arm, j, q, freqs, 0.3 * arm.input_limit[j], kv=g.kv_v_s_per_rad)
        fo, ff = fit_first_order(open_fr), fit_first_order(fb_fr)
        progress.step(f"frequency response joint {j + 1} theta2 {t2:g}")
        name = f"joint_{j + 1}" + (f" theta_2={t2:g}" if j == 0 else "")
        k = ident.joints.index(f"joint_{j + 1}")
        table = j != 0 or t2 == ident.table_4_theta_2_deg
        rows.append(
            Row(
                "Table 4 (3.4)",
                f"{name} open-loop T (s)",
                ident.open_loop_time_constant_s[k] if table else None,
                fo.time_constant_s,
                "" if table else "Fig. 4 configuration; Table 4 lists one",
            )
        )
        rows.append(
            Row(
                "Table 4 (5.1)",
                f"{name} T under velocity feedback (s)",
                ident.feedback_time_constant_s[k] if table else None,
                ff.time_constant_s,
                "Kv designed from this tau on the model; the fit includes the velocity quantization"
                if table
                else f"Kv of theta_2 = {ident.table_4_theta_2_deg:g} deg held (one circuit)",
            )
        )
        if j != 0 or t2 == ident.table_4_theta_2_deg:
            rows.append(_phase_row(name, open_fr, fo, PlantConfig().control_period_s))
        col = {0: 0, 3: 1, 5: 2}[j]
        fine = np.geomspace(0.1, 30, 200)
        for fr, fit, lbl, mark in ((open_fr, fo, "open loop", "o"), (fb_fr, ff, "velocity feedback", "s")):
            extra = {"color": colors[t2]} if j == 0 else {}
            where = f", theta_2 {t2:g}" if j == 0 else ""
            axes[0, col].loglog(
                fr.frequency_hz,
                np.abs(fr.response),
                mark,
                ms=4,
                label=f"{lbl}{where}: T={fit.time_constant_s:.3f} s",
                **extra,
            )
            axes[0, col].loglog(fine, np.abs(fit.response(fine)), "-", lw=1, **extra)
            # phase unwrapped from the lowest frequency: a response past -180 deg is drawn there
            axes[1, col].semilogx(fr.frequency_hz, np.degrees(np.unwrap(np.angle(fr.response))), mark, ms=4, **extra)
            axes[1, col].semilogx(fine, np.degrees(np.unwrap(np.angle(fit.response(fine)))), "-", lw=1, **extra)
        axes[0, col].set_title(f"joint {j + 1}" + (" (Fig. 4: theta_2 = 0, 45, 90 deg)" if j == 0 else ""))
        axes[0, col].legend(fontsize=6)
        axes[1, col].axhline(-180.0, color="0.7", lw=0.8)
        axes[1, col].set_xlabel("frequency (Hz)")
    axes[0, 0].set_ylabel("|theta / u| (rad/V)")
    axes[1, 0].set_ylabel("phase (deg)")
    fig.suptitle("Figs. 4-6: frequency responses and fits of K/(s(Ts+1)) (in-process, other joints held)")
    fig.tight_layout()
    fig.savefig(out / "fig4-6_frequency_response.png", dpi=90)
    plt.close(fig)
    # the model's J_ii at Table 4's configuration (theta_2 from the data file, an assumption)
    model_j = Arm.of(arm).table_4_inertias
    listed = [arm.index(n) for n in ident.joints]
    for name, j_paper, m in zip(
        ident.joints, np.array(ident.open_loop_time_constant_s) * arm.back_emf_damping[listed], model_j[listed]
    ):
        rows.append(
            Row(
                "Table 4 (eq. 12)",
                f"{name} J_ii = T C (kg m^2)",
                float(j_paper),
                m,
                "model M_ii from Table 2 (joint 1 at theta_2 = 45 deg); rotors, gripper not in Table 2",
            )
        )
    return rows


def _phase_row(name: str, fr, fit, dt: float) -> Row:
    """Fig. 4's "no phase curve passes -180 deg", checked at the highest frequency: the
    sampled plant's open-loop phase against the continuous model -90 - atan(w T), which
    never passes -180 deg; an armature lag L/R adds -atan(w L/R), so the paper's statement
    bounds L/R <= 1/(w^2 T) (atan(w T) + atan(w L/R) <= 90 deg)."""
    f = float(fr.frequency_hz[-1])
    w = 2 * math.pi * f
    measured = float(np.degrees(np.unwrap(np.angle(fr.response)))[-1])
    model = -90.0 - math.degrees(math.atan(w * fit.time_constant_s))
    hold = math.degrees(w * dt / 2)
    bound_us = 1e6 / (w * w * fit.time_constant_s)
    return Row(
        "Figs. 4-6 phase (3.4)",
        f"{name} open-loop phase at {f:g} Hz (deg)",
        None,
        measured,
        f"paper: no curve past -180 deg. Continuous model {model:.1f} deg (never past -180); "
        f"the 1 kHz hold adds -{hold:.1f} deg; an armature L/R above {bound_us:.0f} us would "
        "pass -180 deg (inductance neglected, 3.3)",
    )


def stiffness(out: Path, progress: Progress) -> list[Row]:
    from ddarm_sim.experiments.stiffness import measure_stiffness

    arm = load_arm_params()
    st = arm.results.servo_stiffness
    q = np.radians([0.0, 45.0, 0.0, 0.0, 0.0, 0.0])
    rows = []
    for name, length, ks0, ks1 in zip(
        st.joints, st.link_length_m, st.ks_uncompensated_n_per_mm, st.ks_compensated_n_per_mm
    ):
        r0 = measure_stiffness(arm, name, length, q, compensated=False)
        r1 = measure_stiffness(arm, name, length, q, compensated=True)
        progress.step(f"stiffness {name}")
        note = "the paper's Ks does not follow from the gains of 5.2 (eq. 21: Ks = Kp*/l^2)"
        rows.append(Row("Table 5 (7.2)", f"{name} Ks without compensation (N/mm)", ks0, r0.ks_n_per_mm, note))
        rows.append(Row("Table 5 (7.2)", f"{name} Ks with compensation (N/mm)", ks1, r1.ks_n_per_mm, note))
        rows.append(
            Row(
                "Table 5 (7.2)",
                f"{name} Ks eq. 21 without compensation (N/mm)",
                ks0,
                r0.ks_eq21_n_per_mm,
                "Kp* / l^2 from the designed Kp",
            )
        )
        rows.append(
            Row(
                "Table 5 (7.2)",
                f"{name} Ks ratio with/without",
                ks1 / ks0,
                r1.ks_n_per_mm / r0.ks_n_per_mm,
                "the same compensator and plant as Fig. 14 (velocity quantization on)",
            )
        )
    return rows


def slow_speed(out: Path, progress: Progress) -> list[Row]:
    from ddarm_sim.experiments.slow_speed import kv_limit, ramp_run, ripple_deg_s

    plt = pyplot()
    arm = load_arm_params()
    limit = kv_limit(arm)
    quantum = math.degrees(arm.velocity_quantum[5])
    rows = [
        Row(
            "Fig. 8 slow-speed vibration (5.1)",
            "joint_6 Kv limit J/(K* dt) (V s/rad)",
            None,
            limit,
            "paper: limit found by experiment (Table 4 Kv column, other units)",
        )
    ]
    fig, axes = plt.subplots(2, 3, figsize=(13, 5.5), sharex=True)
    for col, factor in enumerate((0.05, 0.5, 1.5)):
        tape = ramp_run(arm, factor * limit)
        ripple = ripple_deg_s(tape)
        rows.append(
            Row(
                "Fig. 8 slow-speed vibration (5.1)",
                f"joint_6 speed ripple at Kv = {factor:g} x limit (deg/s)",
                None,
                ripple,
                f"one velocity quantum = {quantum:g} deg/s",
            )
        )
        axes[0, col].plot(tape.time_s, np.degrees(tape.true_position[:, 5]), label="position")
        axes[0, col].plot(tape.time_s, np.degrees(tape.reference_position[:, 5]), "k--", lw=1, label="reference")
        axes[1, col].plot(tape.time_s, np.degrees(tape.true_velocity[:, 5]), lw=0.8, label="true")
        axes[1, col].plot(tape.time_s, np.degrees(tape.velocity[:, 5]), lw=0.8, label="measured")
        axes[0, col].set_title(f"Kv = {factor:g} x limit ({factor * limit:.2f} V s/rad)")
        axes[1, col].set_xlabel("time (s)")
    axes[0, 0].set_ylabel("joint 6 (deg)")
    axes[1, 0].set_ylabel("speed (deg/s)")
    axes[0, 0].legend(fontsize=8)
    axes[1, 0].legend(fontsize=8)
    fig.suptitle("Fig. 8: slow motion at one velocity quantum (in-process)")
    fig.tight_layout()
    fig.savefig(out / "fig8_slow_speed.png", dpi=90)
    plt.close(fig)
    progress.step("slow speed")
    return rows


REPEATABILITY_TRIALS = 200


def repeatability(out: Path, progress: Progress, trials: int = REPEATABILITY_TRIALS) -> list[Row]:
    from ddarm_sim.experiments.repeatability import run_trials

    plt = pyplot()
    arm = load_arm_params()
    paper = arm.results.repeatability_deg
    rows = []
    fig, axes = plt.subplots(2, 3, figsize=(13, 6))
    for col, joint in enumerate(("joint_1", "joint_4", "joint_6")):
        for r, comp in enumerate((False, True)):
            res = run_trials(arm, joint, comp, trials, workers=2)
            progress.step(f"repeatability {joint} {'with' if comp else 'without'} lag ({trials} trials)")
            tag = "with lag" if comp else "without lag"
            p_mean = {
                ("joint_1", False): paper.joint_1_offset_uncompensated,
                ("joint_1", True): paper.joint_1_offset_compensated,
            }.get((joint, comp))
            p_sd = {
                ("joint_1", True): paper.joint_1_sd_compensated,
                ("joint_4", True): paper.joint_4_sd,
                ("joint_6", True): paper.joint_6_sd,
            }.get((joint, comp))
            note = "spread from quantization, stick-slip and a seeded torque ripple (data file); not tuned"
            rows.append(
                Row("Fig. 14 repeatability (7.1)", f"{joint} mean error {tag} (deg)", p_mean, res.mean_deg, note)
            )
            rows.append(
                Row(
                    "Fig. 14 repeatability (7.1)",
                    f"{joint} SD {tag} (deg)",
                    p_sd,
                    res.sd_deg,
                    note
                    if joint == "joint_1" or not comp
                    else "paper's SD for joints 4 and 6 read here as the compensated case",
                )
            )
            ax = axes[r, col]
            ax.hist(res.errors_deg, bins=25)
            ax.set_title(f"{joint} {tag}: mean {res.mean_deg:.3f}, SD {res.sd_deg:.4f} deg", fontsize=9)
            ax.set_xlabel("final error (deg, external encoder)")
    fig.suptitle(f"Fig. 14: positioning repeatability, {trials} trials each (in-process)")
    fig.tight_layout()
    fig.savefig(out / "fig14_repeatability.png", dpi=90)
    plt.close(fig)
    return rows


INDIRECT_DRIVE_TRIALS = 50


def indirect_drive(out: Path, progress: Progress, trials: int = INDIRECT_DRIVE_TRIALS) -> list[Row]:
    """Section 4: the same arm and motors, direct and geared, same control design."""
    from ddarm_sim.experiments.indirect_drive import damping_comparison, inertia_variation, step_at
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


def reproduce(out: Path, everything: bool = False) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    progress = Progress(10 + (6 + 5 + 3 + 1 + 6 + 4 if everything else 0))
    rows: list[Row] = []
    step_rows, step_tapes = steps(out, progress)
    rows += step_rows
    figure_steps(step_tapes, out / "fig9_step_response.png")
    ff_rows, ff_tapes = feedforward(out, progress)
    rows += ff_rows
    figure_feedforward(ff_tapes, out / "fig12_feedforward.png")
    animate_run(out, "feedforward_joint_4_full", "Fig. 12 (d): joint 4, full feedforward")
    if everything:
        rows += speed_limit(out, progress)
        rows += two_joints(out, progress)
        rows += identification(out, progress)
        rows += stiffness(out, progress)
        rows += slow_speed(out, progress)
        rows += repeatability(out, progress)
        rows += indirect_drive(out, progress)
    lines = [
        "# DDArm against the paper",
        "",
        f"Generated by `ddarm reproduce{' --all' if everything else ''}`. Graph experiments ran "
        "through the ROS 2 node graph (recorded bags under runs/); Table 4 and Table 5 in-process "
        "on the same Plant. Ratio = DDArm / paper.",
        "",
        "| experiment | quantity | paper | DDArm | ratio | note |",
        "|---|---|---|---|---|---|",
    ]
    lines += ["| " + " | ".join(r.cells()) + " |" for r in rows]
    from ddarm_description.params import assumptions

    lines += [
        "",
        "## Assumptions",
        "",
        "What the paper does not give, as the data file "
        "(ddarm_description/config/ddarm_arm.yaml) states it, each with its reason:",
        "",
        "| key | assumption |",
        "|---|---|",
    ]
    lines += [f"| `{key}` | {text.replace('|', chr(92) + '|')} |" for key, text in assumptions()]
    lines += ["", "## Figures", ""] + [
        f"![{p.stem}]({p.name})" for p in sorted([*out.glob("*.png"), *out.glob("*.gif")])
    ]
    report = out / "README.md"
    report.write_text("\n".join(lines) + "\n")
    return report
