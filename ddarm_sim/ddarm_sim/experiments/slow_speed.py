"""Slow-speed vibration (5.1, Fig. 8), in-process on the full Plant.

Joint 6 follows a ramp at one velocity quantum (4 deg/s) with velocity gains below
and above the quantization limit of gains.quantization_kv_limit (J / (K* dt)). The
velocity reading alternates between 0 and one quantum in every case; the joint's
true speed ripples with an amplitude that grows with Kv, and past the limit it
swings by more than one quantum: the vibration of Fig. 8.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
import yaml

from ddarm_control.gains import inertia_at, quantization_kv_limit
from ddarm_description.params import ArmParams, load_arm_params
from ddarm_sim.analysis.figures import pyplot
from ddarm_sim.analysis.tape import Tape
from ddarm_sim.experiments.rows import Progress, Row
from ddarm_sim.runs.scenario import load_scenario
from ddarm_sim.runs.simulate import simulate

Q0_DEG = [0.0, 45.0, 0.0, -45.0, 0.0, 0.0]


def ramp_run(params: ArmParams, kv: float, joint: int = 5, seconds: float = 2.0) -> Tape:
    quantum_deg_s = math.degrees(params.velocity_quantum[joint])
    data = {
        "name": "slow_speed",
        "description": "Fig. 8 ramp at one velocity quantum",
        "duration_s": seconds,
        "initial_position_deg": Q0_DEG,
        "reference": [
            {"type": "ramp", "joint": params.joint_names[joint], "speed_deg_s": quantum_deg_s, "start_s": 0.2}
        ],
        "controller": {"joints": {params.joint_names[joint]: {"kv_v_s_per_rad": float(kv)}}},
        "feedforward": {"components": "gravity"},
    }
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "slow_speed.yaml"
        path.write_text(yaml.safe_dump(data))
        return simulate(load_scenario(path, params), params)


def ripple_deg_s(tape: Tape, joint: int = 5, from_s: float = 1.0) -> float:
    """Peak-to-peak true speed (deg/s) after the start-up transient."""
    v = np.degrees(tape.true_velocity[tape.time_s >= from_s, joint])
    return float(v.max() - v.min())


def kv_limit(params: ArmParams, joint: int = 5, period_s: float = 1e-3) -> float:
    j = inertia_at(params, np.radians(Q0_DEG))[joint]
    return quantization_kv_limit(float(j), float(params.kstar[joint]), period_s)


# -- the rows of `ddarm reproduce --all` --------------------------------------------
def report_rows(out: Path, progress: Progress) -> list[Row]:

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
