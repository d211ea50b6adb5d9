"""Computed-torque control: section 6's model of the arm used as a centralised law.

Joint-space inverse dynamics with PD on the error (the "computed torque" method):

    a   = theta''_r + Kd (theta'_r - theta') + Kp (theta_r - theta)
    tau = M(theta) a + b(theta, theta') + g(theta) + f(theta'_r)          (RNEA, eq. 2)
    u   = (tau + C theta') / K*                                          (drive, eq. 8)

With a perfect model every joint then obeys e'' + Kd e' + Kp e = 0, decoupled, at every
configuration. Friction f (Coulomb and viscous, the data file's) is taken at the
reference velocity: the measured velocity is quantized (5.1) and its sign flips at rest.

Gains (derived here, per joint i): the same closed-loop poles as the paper's servo of
that joint at the design configuration. The paper's servo gives J s^2 + (J/tau) s + K*Kp
(gains.py), i.e. 2 zeta omega_n = 1/tau and omega_n = 1/(2 zeta tau), with tau Table 4's
time constant under feedback (the neighbour rule for joints 2, 3, 5); so

    Kd_i = 1 / tau_i,     Kp_i = Kd_i^2 / (4 zeta^2)     [1/s, 1/s^2]

The velocity gain seen by the joint, M_ii Kd, is then the paper's J/tau: the same
amplification of the velocity quantum (5.1's limit), so the comparison is at equal
bandwidth and equal noise; what differs is that the model, not the gain, handles the
coupling, gravity and the change of inertia with the configuration. Options:
``damping_factor`` (zeta, default the paper servo's), ``payload_kg`` (the model's).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ddarm_description.model import Arm

from ..gains import DEFAULT_DAMPING_FACTOR, design_gains
from .interface import Controller, TickInputs


class ComputedTorque(Controller):
    def __init__(
        self, arm, joints, period_s, q_design, damping_factor: float = DEFAULT_DAMPING_FACTOR, payload_kg: float = 0.0
    ) -> None:
        super().__init__(arm, joints, period_s, q_design)
        tau = np.array([g.feedback_time_constant_s for g in design_gains(arm, self.q_design, damping_factor)])
        self.kd = 1.0 / tau
        self.kp = self.kd**2 / (4.0 * damping_factor**2)
        self.model = Arm.of(arm, payload_kg).model
        self.data = self.model.createData()
        self.kstar = np.array(arm.kstar)
        self.c = np.array(arm.back_emf_damping)
        self.fc = np.array(arm.coulomb_friction)
        self.bv = np.array(arm.viscous_friction)

    def update(self, inputs: TickInputs) -> np.ndarray:
        q, qd = inputs.position, inputs.velocity
        a = (
            inputs.reference_acceleration
            + self.kd * (inputs.reference_velocity - qd)
            + self.kp * (inputs.reference_position - q)
        )
        vr = inputs.reference_velocity
        tau = pin.rnea(self.model, self.data, q, qd, a) + self.fc * np.sign(vr) + self.bv * vr
        u = (tau + self.c * qd) / self.kstar
        return u[self.indices]
