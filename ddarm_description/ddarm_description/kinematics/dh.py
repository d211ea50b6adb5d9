"""Table 1's Denavit-Hartenberg chain computed directly (no URDF, no Pinocchio).

Standard DH (3.1): the transform from frame i-1 to frame i is
``Rz(theta_i) Tz(s_i) Tx(a_i) Rx(alpha_i)``. Used to generate the URDF and, in the
tests, as the independent reference the URDF model is checked against.
"""

from __future__ import annotations

import numpy as np

from ..params import DH, ArmParams


def rot_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def homogeneous(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = translation
    return out


def dh_offset(dh: DH) -> np.ndarray:
    """The constant part Tz(s) Tx(a) Rx(alpha) of one DH transform."""
    return homogeneous(rot_x(dh.alpha_rad), np.array([dh.a_m, 0.0, dh.s_m]))


def dh_transform(dh: DH, theta: float) -> np.ndarray:
    """Frame i-1 -> frame i: Rz(theta) Tz(s) Tx(a) Rx(alpha)."""
    return homogeneous(rot_z(theta), np.zeros(3)) @ dh_offset(dh)


def dh_frames(params: ArmParams, q: np.ndarray) -> list[np.ndarray]:
    """World poses of DH frames 0..6 at joint angles q (frame 0 is the base)."""
    frames = [np.eye(4)]
    for joint, theta in zip(params.joints, np.asarray(q, dtype=float)):
        frames.append(frames[-1] @ dh_transform(joint.dh, float(theta)))
    return frames
