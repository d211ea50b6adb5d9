"""PNG figures of a run (matplotlib, Agg): position and velocity against the
reference, error, torque and voltage, one column per moving joint."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ddarm_sim.analysis.metrics import moving_joints
from ddarm_sim.analysis.tape import Tape


def pyplot():
    """matplotlib.pyplot on the Agg backend (PNG files, no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def run_figures(tape: Tape, out_dir: Path, title: str) -> list[Path]:
    plt = pyplot()

    out_dir.mkdir(parents=True, exist_ok=True)
    joints = moving_joints(tape) or [0]
    t = tape.time_s
    panels = [
        ("position (deg)", lambda j: (np.degrees(tape.true_position[:, j]), np.degrees(tape.reference_position[:, j]))),
        ("velocity (deg/s)", lambda j: (np.degrees(tape.velocity[:, j]), np.degrees(tape.reference_velocity[:, j]))),
        ("error (deg)", lambda j: (np.degrees(tape.reference_position[:, j] - tape.true_position[:, j]), None)),
        ("torque (N m)", lambda j: (tape.torque[:, j], None)),
        ("voltage u (V)", lambda j: (tape.voltage[:, j], None)),
    ]
    fig, axes = plt.subplots(len(panels), len(joints), figsize=(4.5 * len(joints), 11), sharex=True, squeeze=False)
    for c, j in enumerate(joints):
        for r, (label, f) in enumerate(panels):
            y, ref = f(j)
            ax = axes[r, c]
            ax.plot(t, y, lw=1.2, label="measured" if r == 1 else "response")
            if ref is not None:
                ax.plot(t, ref, "--", lw=1.0, color="k", label="reference")
            ax.grid(alpha=0.3)
            if c == 0:
                ax.set_ylabel(label)
            if r == 0:
                ax.set_title(tape.joint_names[j])
                ax.legend(fontsize=8)
        axes[-1, c].set_xlabel("simulated time (s)")
    fig.suptitle(title)
    fig.tight_layout()
    path = out_dir / "run.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return [path]
