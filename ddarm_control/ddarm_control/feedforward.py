"""Feedforward of the computed torque, eq. (18), with selectable components (Fig. 12).

tau_r = M(theta_r) theta''_r + b(theta_r, theta'_r) + g(theta_r) + f_c(theta'_r),
f_c = Fc sign(theta'_r) + b_v theta'_r (Coulomb and viscous friction at brushes and
bearings). Components, as in Fig. 12:
  none                      no feedforward
  gravity                   g(theta_r)                                       (b)
  gravity+damping+coulomb   g + f_c, and the servo adds Kv* theta'_r         (c)
  full                      RNEA (all of eq. 18) + f_c, servo adds Kv* theta'_r (d)
The model may differ from the plant's (``payload_kg``), to study model error.
"""

from __future__ import annotations

from typing import Literal, get_args

import numpy as np
import pinocchio as pin

from ddarm_description.model import Arm
from ddarm_description.params import ArmParams

Components = Literal["none", "gravity", "gravity+damping+coulomb", "full"]
COMPONENTS: tuple[str, ...] = get_args(Components)


class Feedforward:
    def __init__(self, arm: Arm | ArmParams, components: Components = "full", payload_kg: float = 0.0) -> None:
        if components not in COMPONENTS:
            raise ValueError(f"components must be one of {COMPONENTS}, got {components!r}")
        self.components = components
        arm = Arm.of(arm, payload_kg)
        params = arm.params
        self.model = arm.model
        self.data = arm.new_data()
        self.fc = np.array(params.coulomb_friction)
        self.bv = np.array(params.viscous_friction)

    @property
    def add_velocity_term(self) -> bool:
        """Whether the servo adds Kv* theta'_r (cases c and d)."""
        return self.components in ("gravity+damping+coulomb", "full")

    def friction(self, velocity: np.ndarray) -> np.ndarray:
        return self.fc * np.sign(velocity) + self.bv * velocity

    def torque(self, position: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray) -> np.ndarray:
        """tau_r for one sample (6,)."""
        if self.components == "none":
            return np.zeros(6)
        if self.components == "gravity":
            return pin.computeGeneralizedGravity(self.model, self.data, position).copy()
        if self.components == "gravity+damping+coulomb":
            return pin.computeGeneralizedGravity(self.model, self.data, position) + self.friction(velocity)
        return pin.rnea(self.model, self.data, position, velocity, acceleration) + self.friction(velocity)

    def torques(self, position: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray) -> np.ndarray:
        """tau_r for N samples (N, 6)."""
        position, velocity, acceleration = (np.asarray(x, dtype=float) for x in (position, velocity, acceleration))
        if self.components == "none":
            return np.zeros_like(position)
        # the rigid-body part row by row, the friction over the block: element for element
        # the sums ``torque`` makes, so both give the same bits
        if self.components == "full":
            rigid = [pin.rnea(self.model, self.data, q, v, a) for q, v, a in zip(position, velocity, acceleration)]
        else:
            rigid = [pin.computeGeneralizedGravity(self.model, self.data, q) for q in position]
        out = np.array(rigid).reshape(position.shape)
        return out if self.components == "gravity" else out + self.friction(velocity)
