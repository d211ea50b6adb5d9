"""One joint's servo over ticks (ROS-free): what the servo node and ``ddarm simulate``
both run, so the graph and the in-process loop answer every tick with the same bits.

``JointServo`` holds the law (servo.py), its state, the joint's columns of the current
reference and the feedforward torques computed for that reference. ``answer(tick,
position, velocity)`` returns the command for that tick, or why it cannot answer yet
(``Waiting``). A tick is answered once: asked again (a re-sent state) it returns the
same command (``repeat=True``) without advancing the law's state; an earlier tick is
stale.
"""
from __future__ import annotations

from enum import Enum
from typing import NamedTuple

import numpy as np

from .servo import ServoLaw, ServoState
from .trajectory import Sampled


class Waiting(Enum):
    STALE_STATE = "stale_state"                  # a state older than the last answered tick
    REFERENCE = "waiting_reference"              # no reference yet
    FEEDFORWARD = "waiting_feedforward"          # no feedforward for the current reference


class Command(NamedTuple):
    tick: int
    voltage: float
    feedforward: float          # u_ff (V)
    error: float                # theta_r - theta (rad)
    brake_active: bool
    saturated: bool
    reference_position: float
    lag_state: float
    reference_id: int           # the reference this command follows
    repeat: bool = False        # the cached answer to a tick already answered


class JointServo:
    def __init__(self, law: ServoLaw, dt: float, require_feedforward: bool = True) -> None:
        self.law = law
        self.dt = dt
        self.require_feedforward = require_feedforward
        #: set when the feedforward node is known to be gone: answer on feedback alone
        self.feedforward_gone = False
        self.state = ServoState()
        self.reference: Sampled | None = None        # this joint's columns (n x 1)
        self.reference_id: int | None = None
        self._ff: tuple[int, np.ndarray, bool] | None = None   # (reference id, tau_r column, velocity term)
        self.answered: Command | None = None

    def set_reference(self, reference: Sampled, reference_id: int) -> None:
        """This joint's columns of a reference (``Sampled.joint(i)``)."""
        self.reference, self.reference_id = reference, reference_id

    def set_feedforward(self, reference_id: int, torque: np.ndarray, add_velocity_term: bool) -> None:
        """tau_r of this joint for every row of the reference ``reference_id``."""
        self._ff = (reference_id, torque, add_velocity_term)

    @property
    def has_feedforward(self) -> bool:
        return self._ff is not None

    def answer(self, tick: int, position: float, velocity: float) -> Command | Waiting:
        last = self.answered
        if last is not None:
            if tick == last.tick:
                return last._replace(repeat=True)
            if tick < last.tick:
                return Waiting.STALE_STATE
        ref = self.reference
        if ref is None:
            return Waiting.REFERENCE
        ff = self._ff
        if ff is not None and ff[0] != self.reference_id:
            ff = None
        if self.require_feedforward and ff is None and not self.feedforward_gone:
            return Waiting.FEEDFORWARD
        row = ref.index(tick)
        position_ref = float(ref.position[row, 0])
        tau_ff = float(ff[1][row]) if ff is not None else 0.0
        u_ff = self.law.feedforward_voltage(tau_ff, float(ref.velocity[row, 0]),
                                            ff[2] if ff is not None else False)
        self.state, out = self.law.step(self.state, position_ref, position, velocity, u_ff, self.dt)
        self.answered = Command(tick, out.voltage, u_ff, out.error, out.brake_active, out.saturated,
                                position_ref, self.state.lag_state, self.reference_id)
        return self.answered
