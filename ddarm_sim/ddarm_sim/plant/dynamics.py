"""Rigid-body dynamics of the arm, eq. (3), with Pinocchio.

tau = M(q) qdd + b(q, qd) + g(q) + f_d. Forward dynamics uses the articulated-body
algorithm (``aba``); the mass matrix (``crba``), gravity and bias (``rnea``) are
exposed for analysis, gain design and the feedforward.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ddarm_description.model import Arm
from ddarm_description.params import ArmParams


class ArmDynamics:
    """The arm's Pinocchio model (with an optional tip payload) and data of its own.

    The model is the Arm's (shared); without gravity it is a copy of it."""

    def __init__(self, arm: Arm | ArmParams, payload_kg: float = 0.0, gravity: bool = True) -> None:
        self.arm = Arm.of(arm, payload_kg)
        self.params = self.arm.params
        self.payload_kg = payload_kg
        self.model = self.arm.model
        if not gravity:
            self.model = self.arm.model_copy()
            self.model.gravity.linear = np.zeros(3)
        self.data = self.model.createData()
        self.nv = self.model.nv
        self._lower = np.tril_indices(self.nv, -1)  # Pinocchio fills the upper triangle only

    def _symmetric(self, upper: np.ndarray) -> np.ndarray:
        m = upper.copy()
        m[self._lower] = m.T[self._lower]
        return m

    def _check(self, name: str, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if x.shape != (self.nv,):
            raise ValueError(f"{name}.shape={x.shape} but the arm has nv={self.nv}")
        return x

    def forward(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Joint accelerations for torques tau (ABA)."""
        return pin.aba(self.model, self.data, q, v, tau).copy()

    def inverse(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Torques for accelerations a (RNEA): M a + b + g."""
        return pin.rnea(self.model, self.data, self._check("q", q), self._check("v", v), self._check("a", a)).copy()

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q), symmetric (CRBA fills the upper triangle)."""
        return self._symmetric(pin.crba(self.model, self.data, self._check("q", q)))

    def inverse_mass_matrix(self, q: np.ndarray) -> np.ndarray:
        return self._symmetric(pin.computeMinverse(self.model, self.data, q))

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """g(q): the holding torques, eq. (3)'s fg."""
        return pin.computeGeneralizedGravity(self.model, self.data, self._check("q", q)).copy()

    def bias(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """b(q, qd) + g(q): Coriolis, centrifugal and gravity torques."""
        return pin.nonLinearEffects(self.model, self.data, self._check("q", q), self._check("v", v)).copy()

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        return float(pin.computeKineticEnergy(self.model, self.data, q, v))

    def potential_energy(self, q: np.ndarray) -> float:
        """m g^T p summed over links (eq. 2), zero at the base frame's origin."""
        return float(pin.computePotentialEnergy(self.model, self.data, q))

    def point_jacobian(self, frame: str, point: np.ndarray, q: np.ndarray) -> np.ndarray:
        """3 x nv linear Jacobian, base axes, of a point fixed in a model frame."""
        fid = self.model.getFrameId(frame)
        if fid >= self.model.nframes:
            raise KeyError(f"unknown frame {frame!r}")
        pin.framesForwardKinematics(self.model, self.data, q)
        jac = pin.computeFrameJacobian(self.model, self.data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        r = self.data.oMf[fid].rotation @ np.asarray(point, dtype=float)
        skew = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
        return jac[:3, :] - skew @ jac[3:, :]

    def frame_position(self, frame: str, q: np.ndarray) -> np.ndarray:
        fid = self.model.getFrameId(frame)
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[fid].translation.copy()
