"""External disturbances (7.2): a force at a point of a link, and joint torques.

A force F (base axes) at a point fixed in a model frame acts on the joints as
J_p(q)^T F, with J_p the point's linear Jacobian; ``joint_torque`` adds directly.
Table 5's experiment is a force at the tip of link i at distance l.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ddarm_sim.plant.dynamics import ArmDynamics


@dataclass(frozen=True)
class Disturbance:
    frame: str = ""  # empty: no point force
    point_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    force_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    joint_torque_nm: tuple[float, ...] = field(default_factory=lambda: (0.0,) * 6)

    def __post_init__(self) -> None:
        values = (*self.point_m, *self.force_n, *self.joint_torque_nm)
        if not np.all(np.isfinite(values)):
            raise ValueError("disturbance values must be finite")
        if len(self.joint_torque_nm) != 6:
            raise ValueError(f"joint_torque_nm needs 6 values, got {len(self.joint_torque_nm)}")

    @property
    def is_zero(self) -> bool:
        return not any(self.force_n) and not any(self.joint_torque_nm)

    def joint_torques(self, dynamics: ArmDynamics, q: np.ndarray) -> np.ndarray:
        tau = np.array(self.joint_torque_nm, dtype=float)
        if self.frame and any(self.force_n):
            tau += dynamics.point_jacobian(self.frame, np.array(self.point_m), q).T @ np.array(self.force_n)
        return tau


NO_DISTURBANCE = Disturbance()
