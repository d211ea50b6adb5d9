"""The paper's servo (Fig. 3) as a ``Controller``: one servo law per joint (servo.py).

The same law the servo nodes run (ddarm_control.servo, gains from ddarm_control.gains),
reached through the controller interface, so it can be compared with other laws in the
same way (``ddarm compare``). Options: ``damping_factor`` (5.2), ``brake`` (1: the speed
limit of 5.3, 0: none), ``feedforward`` (1: add the feedforward voltage of tau_r),
``velocity_term`` (1, the default: also Kv* theta'_r, as the servo nodes do with the
components gravity+damping+coulomb and full; 0 for none and gravity).
"""

from __future__ import annotations

import numpy as np

from ..controller import ControllerSpec, JointControl, servo_config
from ..gains import DEFAULT_DAMPING_FACTOR
from ..servo import ServoState, servo_law
from .interface import Controller, TickInputs


class PaperServo(Controller):
    def __init__(
        self,
        arm,
        joints,
        period_s,
        q_design,
        damping_factor: float = DEFAULT_DAMPING_FACTOR,
        brake: float = 1.0,
        feedforward: float = 1.0,
        velocity_term: float = 1.0,
    ) -> None:
        super().__init__(arm, joints, period_s, q_design)
        spec = ControllerSpec(damping_factor, None, {j: JointControl(brake=bool(brake)) for j in self.joints})
        self.laws = [servo_law(servo_config(arm, spec, j, self.q_design)) for j in self.joints]
        self.states = [ServoState() for _ in self.joints]
        self.feedforward = bool(feedforward)
        self.velocity_term = bool(velocity_term)

    def update(self, inputs: TickInputs) -> np.ndarray:
        out = np.empty(len(self.joints))
        for n, (i, law) in enumerate(zip(self.indices, self.laws)):
            u_ff = (
                law.feedforward_voltage(
                    float(inputs.feedforward_torque[i]), float(inputs.reference_velocity[i]), self.velocity_term
                )
                if self.feedforward
                else 0.0
            )
            self.states[n], step = law.step(
                self.states[n],
                float(inputs.reference_position[i]),
                float(inputs.position[i]),
                float(inputs.velocity[i]),
                u_ff,
                self.period_s,
            )
            out[n] = step.voltage
        return out
