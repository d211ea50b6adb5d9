"""Frequency response and identification of single-link drives (3.4, Figs. 4-6, Table 4).

Joint i is driven with sinusoidal amplifier inputs while the other joints are held
(section 3.4: "all the other joints are mechanically immobilized"; gravity and
friction neglected), open loop (u = excitation) or under velocity feedback
(u = excitation - Kv * measured velocity). Gain and phase of the position against u
at each frequency come from a least-squares fit of the fundamental (with a linear
drift term: the open loop integrates). G(s) = K / (s (T s + 1)) is then fitted to
the complex response by least squares (scipy.optimize.least_squares), giving T and K
(eqs. 11-12). Runs in-process on the same Plant the graph uses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from ddarm_description.model import Arm
from ddarm_description.params import ArmParams, load_arm_params
from ddarm_sim.analysis.figures import pyplot
from ddarm_sim.experiments.rows import Progress, Row
from ddarm_sim.plant.plant import Plant, PlantConfig


@dataclass(frozen=True)
class FrequencyResponse:
    frequency_hz: np.ndarray
    response: np.ndarray  # complex theta / u (rad/V)


@dataclass(frozen=True)
class FirstOrderFit:
    time_constant_s: float
    gain: float  # K (rad/s per V)

    def response(self, frequency_hz: np.ndarray) -> np.ndarray:
        s = 2j * np.pi * np.asarray(frequency_hz)
        return self.gain / (s * (self.time_constant_s * s + 1.0))


def measure_response(
    params: ArmParams,
    joint: int,
    q0: np.ndarray,
    frequencies_hz: np.ndarray,
    amplitude_v: float,
    kv: float = 0.0,
    quantized: bool = True,
    cycles: int = 4,
) -> FrequencyResponse:
    locked = tuple(n for k, n in enumerate(params.joint_names) if k != joint)
    out = []
    for f in frequencies_hz:
        plant = Plant(params, PlantConfig(gravity=False, friction=False, end_stops=False, locked_joints=locked), q0)
        dt = plant.config.control_period_s
        n = int(math.ceil(cycles / f / dt))
        t = np.arange(n) * dt
        u_in = amplitude_v * np.sin(2 * np.pi * f * t)
        y = np.empty(n)
        m = plant.measure()
        u = np.zeros(6)
        for k in range(n):
            y[k] = (m.position if quantized else m.true_position)[joint]
            vel = (m.velocity if quantized else m.true_velocity)[joint]
            u[joint] = u_in[k] - kv * vel
            m = plant.step(u)
        keep = t >= t[-1] / 2  # after the transient
        w = 2 * np.pi * f
        basis = np.column_stack([np.ones(keep.sum()), t[keep], np.sin(w * t[keep]), np.cos(w * t[keep])])
        c = np.linalg.lstsq(basis, y[keep], rcond=None)[0]
        # y = a sin + b cos = Im{(a + j b) e^{jwt}} and u = Im{A e^{jwt}}: G = (a + j b) / A
        out.append((c[2] + 1j * c[3]) / amplitude_v)
    return FrequencyResponse(np.asarray(frequencies_hz, dtype=float), np.array(out))


def fit_first_order(fr: FrequencyResponse) -> FirstOrderFit:
    """Least squares of log-magnitude and phase errors of K/(s(Ts+1))."""

    def residual(x):
        model = FirstOrderFit(math.exp(x[0]), math.exp(x[1])).response(fr.frequency_hz)
        ratio = fr.response / model
        return np.concatenate([np.log(np.abs(ratio)), np.angle(ratio)])

    guess = [math.log(0.1), math.log(abs(fr.response[0]) * 2 * np.pi * fr.frequency_hz[0])]
    sol = least_squares(residual, guess)
    return FirstOrderFit(math.exp(sol.x[0]), math.exp(sol.x[1]))


# -- the rows of `ddarm reproduce --all` --------------------------------------------
def report_rows(out: Path, progress: Progress) -> list[Row]:
    from ddarm_control.gains import design_gains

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
