"""Eq. (3) a second way: the arm's dynamics from the DH frames (Table 1) and the link
inertials (Table 2) directly, without the URDF or Pinocchio (ROS-free, numpy only).

    M(q)   = sum_k m_k J_vk^T J_vk + J_wk^T R_k I_k R_k^T J_wk      (the mass matrix)
    U(q)   = sum_k m_k g z_k(q)                                     (eq. 2's potential)
    h(q, qd) = (dM/dt) qd - 1/2 d/dq (qd^T M qd)                    (Coriolis, centrifugal)
    tau    = M(q) qdd + h(q, qd) + dU/dq                            (eq. 3 without friction)

The derivatives are central finite differences (step 1e-6 rad): slow and approximate
(~1e-6 relative), and independent of the model the simulator uses, which is what the
tests that check the Pinocchio model and the feedforward against it need.
"""

from __future__ import annotations

import numpy as np

from .kinematics import dh_frames
from .params import ArmParams

EPS = 1e-6


def mass_matrix(params: ArmParams, q: np.ndarray) -> np.ndarray:
    frames = dh_frames(params, q)
    m_total = np.zeros((6, 6))
    for k, joint in enumerate(params.joints, start=1):
        rot, org = frames[k][:3, :3], frames[k][:3, 3]
        com = org + rot @ np.array(joint.link.com_m)
        jv = np.zeros((3, 6))
        jw = np.zeros((3, 6))
        for i in range(k):
            z, o = frames[i][:3, 2], frames[i][:3, 3]
            jv[:, i] = np.cross(z, com - o)
            jw[:, i] = z
        inertia = rot @ np.array(joint.link.inertia_kg_m2) @ rot.T
        m_total += joint.link.mass_kg * jv.T @ jv + jw.T @ inertia @ jw
    return m_total


def potential(params: ArmParams, q: np.ndarray) -> float:
    frames = dh_frames(params, q)
    return float(
        sum(
            j.link.mass_kg * params.gravity_m_s2 * (f[:3, 3] + f[:3, :3] @ np.array(j.link.com_m))[2]
            for j, f in zip(params.joints, frames[1:])
        )
    )


def gravity(params: ArmParams, q: np.ndarray) -> np.ndarray:
    """dU/dq."""
    q = np.asarray(q, dtype=float)
    return np.array([(potential(params, q + EPS * e) - potential(params, q - EPS * e)) / (2 * EPS) for e in np.eye(6)])


def coriolis(params: ArmParams, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """h(q, qd) = sum_k (dM/dq_k qd_k) qd - 1/2 [qd^T dM/dq_i qd]_i."""
    q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
    dm = [(mass_matrix(params, q + EPS * e) - mass_matrix(params, q - EPS * e)) / (2 * EPS) for e in np.eye(6)]
    mdot = sum(dm[k] * qd[k] for k in range(6))
    return mdot @ qd - 0.5 * np.array([qd @ dm[i] @ qd for i in range(6)])


def inverse_dynamics(params: ArmParams, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """tau = M qdd + h + dU/dq (no friction, no payload)."""
    return mass_matrix(params, q) @ np.asarray(qdd, dtype=float) + coriolis(params, q, qd) + gravity(params, q)
