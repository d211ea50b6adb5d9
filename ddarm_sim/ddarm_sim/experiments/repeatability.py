"""Positioning repeatability (7.1, Fig. 14), in-process (bit-identical to the graph).

Trials: a 10 deg step of one joint from the same start to the same goal, with and
without the phase-lag compensator. The spread has physical causes only: encoder
quantization, stick-slip friction (friction.py) and a seeded white torque ripple
(data file ``repeatability.torque_noise_fraction_of_peak``), a new seed per trial.
After settling (SETTLE_TIME_CONSTANTS of the closed loop's slowest time constant: with the
lag, the pole it leaves near its zero, 3.4 s for joint 1) the joint angle is read by a higher-resolution "external" encoder
(``repeatability.external_encoder_bits``), as in the paper.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from ddarm_control.controller import ControllerSpec, JointControl, servo_config
from ddarm_description.params import ArmParams, load_arm_params
from ddarm_sim.analysis.figures import pyplot
from ddarm_sim.experiments.rows import Progress, Row
from ddarm_sim.runs.scenario import load_scenario
from ddarm_sim.runs.simulate import simulate

Q0_DEG = [0.0, 45.0, 0.0, -45.0, 0.0, 0.0]
STEP_DEG = 10.0
#: a trial lasts this many of the slowest closed-loop time constants after the step
#: (e^-8: the rest of the tail is 0.03 % of it, below the external encoder's step;
#: without the lag, 8.4/omega_n at a damping factor of 0.95)
SETTLE_TIME_CONSTANTS = 8.0
#: at least this long after the step: the geared arm's (section 4) friction slows its
#: last approach well beyond its linear time constants
MIN_SETTLE_S = 0.25


@dataclass(frozen=True)
class RepeatabilityResult:
    joint: str
    compensated: bool
    errors_deg: np.ndarray  # final error per trial, external encoder

    @property
    def mean_deg(self) -> float:
        return float(self.errors_deg.mean())

    @property
    def sd_deg(self) -> float:
        return float(self.errors_deg.std(ddof=1)) if self.errors_deg.size > 1 else 0.0


def trial_duration_s(params: ArmParams, joint: str, compensated: bool) -> float:
    cfg = servo_config(
        params, ControllerSpec(joints={joint: JointControl(lag_compensator=compensated)}), joint, np.radians(Q0_DEG)
    )
    from ddarm_control.gains import inertia_at
    from ddarm_control.lag_compensator import slowest_time_constant

    inertia = float(inertia_at(params, np.radians(Q0_DEG))[params.index(joint)])
    slowest = slowest_time_constant(inertia, cfg.back_emf_damping, cfg.kv_star, cfg.kp_star, cfg.lag)
    return 0.05 + max(SETTLE_TIME_CONSTANTS * slowest, MIN_SETTLE_S)


def run_trials(
    params: ArmParams,
    joint: str,
    compensated: bool,
    trials: int,
    seed: int = 1983,
    progress=None,
    workers: int = 1,
    arm: str = "direct_drive",
) -> RepeatabilityResult:
    """``trials`` seeded trials (seed, seed+1, ...); with ``workers`` > 1 each is a task
    on a Dask LocalCluster of that many processes (sweeps/engine.py, as ``ddarm sweep``
    runs its trials: the result does not depend on ``workers``), else they run here.
    ``arm`` "indirect_drive" runs section 4's geared arm (experiments/indirect_drive.py)."""
    seeds = [seed + k for k in range(trials)]
    if workers > 1 and trials > 1:
        from functools import partial

        from ddarm_sim.sweeps.engine import run_tasks

        errors = np.empty(trials)
        done = [0]

        def take(k: int, result: list[float]) -> None:
            errors[k] = result[0]
            done[0] += 1
            if progress is not None:
                progress(done[0], trials)

        run_tasks(
            partial(_trial_errors, joint, compensated, params=params, arm=arm),
            [[s] for s in seeds],
            take,
            workers=workers,
        )
        return RepeatabilityResult(joint, compensated, errors)
    return RepeatabilityResult(
        joint, compensated, np.array(_trial_errors(joint, compensated, seeds, params, progress, arm))
    )


def _trial_errors(
    joint: str,
    compensated: bool,
    seeds: list[int],
    params: ArmParams | None = None,
    progress=None,
    arm: str = "direct_drive",
) -> list[float]:
    from ddarm_description.indirect_drive import select_arm
    from ddarm_description.params import load_arm_params

    params = params or load_arm_params()
    driven = select_arm(arm, params)
    trials = len(seeds)
    i = params.index(joint)
    duration = trial_duration_s(driven, joint, compensated)
    noise = [params.repeatability.torque_noise_fraction_of_peak * float(t) for t in driven.peak_torque]
    step = 2 * math.pi / 2**params.repeatability.external_encoder_bits
    goal = math.radians(Q0_DEG[i] + STEP_DEG)
    errors = []
    with tempfile.TemporaryDirectory() as d:
        for k in range(trials):
            data = {
                "name": "repeatability",
                "description": "Fig. 14 trial",
                "duration_s": round(duration, 3),
                "initial_position_deg": Q0_DEG,
                "arm": arm,
                "reference": [{"type": "step", "joint": joint, "amplitude_deg": STEP_DEG, "start_s": 0.05}],
                "controller": {"joints": {joint: {"lag_compensator": compensated}}},
                "feedforward": {"components": params.repeatability.feedforward_components},
                "plant": {"seed": seeds[k], "torque_noise_sd_nm": noise},
            }
            path = Path(d) / "trial.yaml"
            path.write_text(yaml.safe_dump(data))
            tape = simulate(load_scenario(path, params), params)
            final = round(float(tape.true_position[-1, i]) / step) * step
            errors.append(math.degrees(final - goal))
            if progress is not None:
                progress(k + 1, trials)
    return errors


# -- the rows of `ddarm reproduce --all` --------------------------------------------
REPEATABILITY_TRIALS = 200


def report_rows(out: Path, progress: Progress, trials: int = REPEATABILITY_TRIALS) -> list[Row]:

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
