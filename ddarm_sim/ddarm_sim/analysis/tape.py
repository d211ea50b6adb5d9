"""The one time-series type of DDArm: a run as arrays, from ``simulate`` or a bag.

Row k is tick k (t_k = k * period), k = 0..N. Per joint (N+1, 6) arrays:
``position``/``velocity`` the encoder and velocity-circuit readings at t_k;
``true_*`` the ground truth; ``reference_*`` theta_r, theta'_r at t_k;
``voltage`` the servo command u_k held over [t_k, t_k+1) and ``torque`` the mean
motor torque over that period (NaN in the last row, which has no next period);
``feedforward`` u_ff and ``brake``/``saturated`` flags of the servo at tick k.
Metrics and figures take a Tape, so in-process runs and recorded runs never fork.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

JOINT_FIELDS = ("position", "velocity", "true_position", "true_velocity", "reference_position",
                "reference_velocity", "voltage", "torque", "feedforward", "brake", "saturated")


@dataclass(frozen=True)
class Tape:
    time_s: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    true_position: np.ndarray
    true_velocity: np.ndarray
    reference_position: np.ndarray
    reference_velocity: np.ndarray
    voltage: np.ndarray
    torque: np.ndarray
    feedforward: np.ndarray
    brake: np.ndarray
    saturated: np.ndarray
    joint_names: tuple[str, ...] = ("joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6")

    def __post_init__(self) -> None:
        n = self.time_s.shape[0]
        for name in JOINT_FIELDS:
            arr = getattr(self, name)
            if arr.shape != (n, 6):
                raise ValueError(f"tape.{name}.shape={arr.shape}, expected ({n}, 6)")

    @property
    def num_rows(self) -> int:
        return self.time_s.shape[0]

    def save(self, path: Path | str) -> None:
        np.savez_compressed(path, joint_names=np.array(self.joint_names),
                            **{f.name: getattr(self, f.name) for f in fields(self) if f.name != "joint_names"})

    @staticmethod
    def load(path: Path | str) -> "Tape":
        with np.load(path) as z:
            data = {k: z[k] for k in z.files}
        names = tuple(str(x) for x in data.pop("joint_names"))
        return Tape(**data, joint_names=names)


class TapeBuilder:
    """Fills a Tape row by row (used by ``simulate``)."""

    def __init__(self, num_rows: int) -> None:
        self.n = num_rows
        self.time_s = np.full(num_rows, np.nan)
        self.cols = {name: np.full((num_rows, 6), np.nan) for name in JOINT_FIELDS}

    def row(self, k: int, **values) -> None:
        for name, value in values.items():
            if name == "time_s":
                self.time_s[k] = value
            else:
                self.cols[name][k] = value

    def build(self) -> Tape:
        return Tape(self.time_s, **self.cols)
