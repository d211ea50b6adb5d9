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
from ddarm_description.params import ArmParams
from ddarm_sim.analysis.metrics import StepMetrics, step_metrics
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
    direct_j = []
    for th in theta_2_deg:
        qq = q.copy()
        qq[1] = math.radians(th)
        direct_j.append(link_inertia(params, qq)[i])
    direct_j = np.array(direct_j)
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
