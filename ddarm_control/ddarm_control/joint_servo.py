"""One joint's servo over ticks (ROS-free): what the servo node and ``ddarm simulate``
both run, so the graph and the in-process loop answer every tick with the same bits.

``JointServo`` holds the law (servo.py), its state, the joint's columns of the current
reference and the feedforward torques computed for that reference: the latest window of
each (a long reference comes in windows: ``trajectory.WindowSchedule``). A tick past the
window held while the reference goes on waits for the next window. ``answer(tick,
position, velocity)`` returns the command for that tick, or why it cannot answer yet
(``Waiting``). A tick is answered once: asked again (a re-sent state) it returns the
same command (``repeat=True``) without advancing the law's state; an earlier tick is
stale.

``CompiledJointServo`` is the same servo in the compiled core (ddarm_core's
``JointServoCore``, the law's tick included): the same answers, bit for bit, in one call;
``joint_servo`` builds the one of a law's core.
"""

from __future__ import annotations

from enum import Enum
from typing import NamedTuple

import numpy as np

import ddarm_core

from .servo import CompiledServoLaw, ServoLaw, ServoState
from .trajectories.reference import Sampled, window_row


class Waiting(Enum):
    STALE_STATE = "stale_state"  # a state older than the last answered tick
    REFERENCE = "waiting_reference"  # no reference (or window) for the tick yet
    FEEDFORWARD = "waiting_feedforward"  # no feedforward for the tick of the current reference


class Command(NamedTuple):
    tick: int
    voltage: float
    feedforward: float  # u_ff (V)
    error: float  # theta_r - theta (rad)
    brake_active: bool
    saturated: bool
    reference_position: float
    lag_state: float
    reference_id: int  # the reference this command follows
    repeat: bool = False  # the cached answer to a tick already answered


class _Feedforward(NamedTuple):
    reference_id: int
    start_tick: int
    end_tick: int
    torque: np.ndarray  # tau_r of this joint, one per tick from start_tick
    add_velocity_term: bool


def _feedforward_span(reference: Sampled | None, n: int, start_tick: int | None, end_tick: int | None):
    """The ticks (first, the reference's last) of ``n`` feedforward torques: by default from
    the held reference's first row, of a reference that ends with them."""
    start = start_tick if start_tick is not None else reference.start_tick if reference is not None else 0
    return start, start + n - 1 if end_tick is None else end_tick


class JointServo:
    def __init__(self, law: ServoLaw, dt: float, require_feedforward: bool = True) -> None:
        self.law = law
        self.dt = dt
        self.require_feedforward = require_feedforward
        #: set when the feedforward node is known to be gone: answer on feedback alone
        self.feedforward_gone = False
        self.state = ServoState()
        self.reference: Sampled | None = None  # this joint's columns (n x 1)
        self.reference_id: int | None = None
        self._ff: _Feedforward | None = None
        self.answered: Command | None = None

    def set_reference(self, reference: Sampled, reference_id: int) -> None:
        """This joint's columns of a reference or of its latest window (``Sampled.joint(i)``)."""
        self.reference, self.reference_id = reference, reference_id

    def set_feedforward(
        self,
        reference_id: int,
        torque: np.ndarray,
        add_velocity_term: bool,
        start_tick: int | None = None,
        end_tick: int | None = None,
    ) -> None:
        """tau_r of this joint at ticks start_tick .. start_tick + len(torque) - 1 of the
        reference ``reference_id``, which ends at ``end_tick`` (defaults: the rows of the
        reference held, a whole reference)."""
        start, end = _feedforward_span(self.reference, len(torque), start_tick, end_tick)
        self._ff = _Feedforward(reference_id, start, end, torque, add_velocity_term)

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
        ref, reference_id = self.reference, self.reference_id
        row = ref.row(tick) if ref is not None else None
        if ref is None or reference_id is None or row is None:
            return Waiting.REFERENCE
        ff, ff_row = self._ff, None
        if ff is not None and ff.reference_id == self.reference_id:
            ff_row = window_row(ff.start_tick, len(ff.torque), ff.end_tick, tick)
        if self.require_feedforward and ff_row is None and not self.feedforward_gone:
            return Waiting.FEEDFORWARD
        position_ref = float(ref.position[row, 0])
        tau_ff = float(ff.torque[ff_row]) if ff is not None and ff_row is not None else 0.0
        add_velocity_term = ff.add_velocity_term if ff is not None and ff_row is not None else False
        u_ff = self.law.feedforward_voltage(tau_ff, float(ref.velocity[row, 0]), add_velocity_term)
        self.state, out = self.law.step(self.state, position_ref, position, velocity, u_ff, self.dt)
        self.answered = Command(
            tick,
            out.voltage,
            u_ff,
            out.error,
            out.brake_active,
            out.saturated,
            position_ref,
            self.state.lag_state,
            reference_id,
        )
        return self.answered


#: JointServoCore.answer's codes (ddarm_core/src/joint_servo.hpp, Answer) but COMMAND and REPEAT
WAITING = {2: Waiting.STALE_STATE, 3: Waiting.REFERENCE, 4: Waiting.FEEDFORWARD}
#: a re-sent state, answered already (Answer::REPEAT); a reading not finite (bindings.cpp)
REPEAT, NOT_FINITE = 1, -1


class CompiledJointServo:
    """``JointServo`` of a compiled law, in the compiled core: the same interface and
    answers; the windows are copied into the core as they are set."""

    def __init__(self, law: CompiledServoLaw, dt: float, require_feedforward: bool = True) -> None:
        self.law, self.dt, self.require_feedforward = law, dt, require_feedforward
        self._core = ddarm_core.JointServoCore(law.spec, dt, require_feedforward)
        self.reference: Sampled | None = None
        self.reference_id: int | None = None

    @property
    def answered(self) -> Command | None:
        """The latest command, as the core holds it (``CompiledServos`` answers there too)."""
        out = self._core.answered
        return None if out is None else Command(*out)

    @property
    def feedforward_gone(self) -> bool:
        return self._core.feedforward_gone

    @feedforward_gone.setter
    def feedforward_gone(self, gone: bool) -> None:
        self._core.feedforward_gone = gone

    @property
    def has_feedforward(self) -> bool:
        return self._core.has_feedforward

    @property
    def state(self) -> ServoState:
        return ServoState(self._core.lag_state, self._core.last_velocity)

    def set_reference(self, reference: Sampled, reference_id: int) -> None:
        self.reference, self.reference_id = reference, reference_id
        self._core.set_reference(
            reference.start_tick, reference.position[:, 0], reference.velocity[:, 0], reference.last_tick, reference_id
        )

    def set_feedforward(
        self,
        reference_id: int,
        torque: np.ndarray,
        add_velocity_term: bool,
        start_tick: int | None = None,
        end_tick: int | None = None,
    ) -> None:
        """As ``JointServo.set_feedforward``."""
        start, end = _feedforward_span(self.reference, len(torque), start_tick, end_tick)
        self._core.set_feedforward(reference_id, start, end, np.asarray(torque, dtype=float), add_velocity_term)

    def answer(self, tick: int, position: float, velocity: float) -> Command | Waiting:
        out = self._core.answer(tick, position, velocity)
        if out.__class__ is tuple:
            return Command(*out)
        if out == REPEAT:  # a re-sent state (the core has answered it)
            return Command(*self._core.answered)._replace(repeat=True)
        return WAITING[out]


class CompiledServos:
    """Several joints' ``CompiledJointServo`` answering one state in one call of the
    compiled core (a composed servos process), each as its own ``answer`` would, and a new
    command written as its JointCommand bytes, stamped with the state's time, into the
    joint's template (``layouts``: messages/cdr.py's ``JointCommandCdr.layout``). ``columns``:
    each joint's place in the state's readings."""

    def __init__(self, servos: list[CompiledJointServo], columns: list[int], layouts: list[tuple]) -> None:
        self._core = ddarm_core.ComposedServos(
            [s._core for s in servos], columns, [ddarm_core.CommandLayout(*layout) for layout in layouts]
        )

    def answer(self, tick: int, sec: int, nanosec: int, position, velocity) -> list[bytes | int | str]:
        """For each joint: a new command's bytes, an int (``REPEAT``, ``NOT_FINITE``: its
        reading is not, and it is not answered; else a code of ``WAITING``), or the
        message of the error its answer raised."""
        return self._core.answer(tick, sec, nanosec, position, velocity)


def joint_servo(law: ServoLaw, dt: float, require_feedforward: bool = True) -> JointServo | CompiledJointServo:
    """The servo over ticks of ``law``, in the law's core."""
    if isinstance(law, CompiledServoLaw):
        return CompiledJointServo(law, dt, require_feedforward)
    return JointServo(law, dt, require_feedforward)
