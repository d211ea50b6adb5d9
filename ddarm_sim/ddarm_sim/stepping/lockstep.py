"""Lockstep: the barrier (which command of each joint a tick applies) and the driver that
advances a tick when every joint that is not faulted has answered it (driver.py's
docstring holds the rules of both modes)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from ddarm_sim.plant.plant import Plant
from ddarm_sim.stepping.driver import (
    Action,
    Driver,
    Fault,
    Readiness,
    RecorderLost,
    Resend,
    StartupFailed,
    Timing,
    resend_gap,
)


class Offer(Enum):
    ACCEPTED = "accepted"
    DUPLICATE = "duplicate"  # a second command for the same tick: first one kept
    STALE = "stale"  # stamped for an earlier tick (e.g. answer to a resend)
    FUTURE = "future"  # stamped for a tick not yet published: refused
    NOT_FINITE = "not_finite"
    WRONG_JOINT = "wrong_joint"


@dataclass
class LockstepBarrier:
    n_joints: int = 6
    tick: int = 0
    voltages: np.ndarray = field(default_factory=lambda: np.zeros(6))
    have: np.ndarray = field(default_factory=lambda: np.zeros(6, bool))
    faulted: np.ndarray = field(default_factory=lambda: np.zeros(6, bool))
    #: joints neither answered nor faulted, kept as a count: ``ready`` is asked at every
    #: command, and three numpy operations on 6-vectors were 11 % of the composed plant
    awaited: int = 6

    def __post_init__(self) -> None:
        self.awaited = int(np.count_nonzero(~self.have & ~self.faulted))

    def offer(self, joint_index: int, tick: int, voltage: float) -> Offer:
        """Take one servo command; returns what happened to it (``_classify``)."""
        if (
            tick != self.tick
            or not 0 <= joint_index < self.n_joints
            or self.have[joint_index]
            or not math.isfinite(voltage)
        ):
            return self._classify(joint_index, tick, voltage)  # not to be taken: why
        self.voltages[joint_index] = voltage
        self.have[joint_index] = True
        if self.faulted[joint_index]:
            self.faulted[joint_index] = False  # it was not awaited
        else:
            self.awaited -= 1
        return Offer.ACCEPTED

    def _classify(self, joint_index: int, tick: int, voltage: float) -> Offer:
        if not 0 <= joint_index < self.n_joints:
            return Offer.WRONG_JOINT
        if not math.isfinite(voltage):
            return Offer.NOT_FINITE
        if tick < self.tick:
            return Offer.STALE
        if tick > self.tick:
            return Offer.FUTURE
        if self.have[joint_index]:
            return Offer.DUPLICATE
        return Offer.ACCEPTED

    @property
    def missing(self) -> np.ndarray:
        """Joints still awaited (faulted joints do not hold the tick back)."""
        return ~self.have & ~self.faulted

    def ready(self) -> bool:
        return self.awaited == 0

    def declare_fault(self) -> np.ndarray:
        """Mark the joints still missing as faulted; returns the newly faulted mask."""
        new = self.missing.copy()
        self.faulted |= new
        self.awaited = 0
        return new

    def pending(self) -> tuple[np.ndarray, np.ndarray]:
        """(u, faulted) to apply for this tick; the barrier stays on it until ``commit``."""
        if not self.ready():
            raise RuntimeError(f"tick {self.tick}: joints {np.flatnonzero(self.missing)} missing")
        u, faulted = self.voltages.copy(), self.faulted.copy()
        u[faulted] = 0.0
        return u, faulted

    def commit(self) -> None:
        """The tick has been stepped: wait for the next one's commands."""
        self.tick += 1
        self.have[:] = False
        self.awaited = self.n_joints - int(np.count_nonzero(self.faulted))


class LockstepDriver(Driver):
    def __init__(self, plant: Plant, timing: Timing, *, recorder_window: int | None = None, **kw) -> None:
        super().__init__(plant, timing, **kw)
        self.barrier = LockstepBarrier(tick=plant.state.tick)
        self.started = False  # a tick has been stepped
        self.resends = 0
        self.tick_resends = 0  # re-sends of the current tick (their gaps double)
        if recorder_window is not None and recorder_window < 1:
            raise ValueError(f"recorder_window must be >= 1 tick (or None: no flow control), got {recorder_window}")
        self.recorder_window = recorder_window
        self.recorded = plant.state.tick  # the latest tick the recorder has written
        self.recorded_at = self.created_at
        self.holds = 0  # times a complete tick waited for the recorder
        self.stalls = 0  # times the plant found it had not run (excuse)
        self.forged_progress = 0  # progress messages for ticks not yet published (ignored)

    def on_command(self, now: float, joint: int, tick: int, voltage: float) -> tuple[Offer | None, list[Action]]:
        """A servo's command. None: not taken (the run is not running)."""
        self.hear(joint)
        if not self.graph_ready:
            return None, []
        outcome = self.barrier.offer(joint, tick, voltage)
        if self.finished:  # the last tick's answers: taken, never stepped
            return outcome, []
        return outcome, (self._advance_unless_held(now) if self.barrier.ready() else [])

    @property
    def last_tick_answered(self) -> bool:
        """The run has finished and every joint not faulted has answered its last tick: the
        run's last command is out (the recorder has it, or takes it before it closes)."""
        return self.finished and self.graph_ready and self.barrier.ready()

    @property
    def recorder_has_all(self) -> bool:
        """Whether the recorder has written every tick published (always, without flow
        control): a finished plant waits for it before it stops, so that the bag gets the
        last ticks even from a recorder that lags on a loaded machine."""
        return self.recorder_window is None or self.recorded >= self.barrier.tick

    def excuse(self, seconds: float) -> None:
        """The plant did not run for ``seconds``: that time counts toward no timeout."""
        self.stalls += 1
        self.published_at += seconds
        if self.sent_at is not None:
            self.sent_at += seconds
        self.recorded_at += seconds

    def on_recorded(self, now: float, tick: int) -> list[Action]:
        """The recorder has written every /joint_states up to ``tick``. A tick beyond the
        one published is no recorder's (a forged or corrupt progress message, which would
        end the flow control for the run): ignored, counted in ``forged_progress``."""
        if tick > self.barrier.tick:
            self.forged_progress += 1
            return []
        if tick > self.recorded:
            self.recorded, self.recorded_at = tick, now
        if self.finished or not self.graph_ready or not self.barrier.ready() or self.held:
            return []
        return self._advance(now)

    @property
    def held(self) -> bool:
        """The next tick would be more than the window ahead of the recorder."""
        return self.recorder_window is not None and self.barrier.tick + 1 - self.recorded > self.recorder_window

    def _advance_unless_held(self, now: float) -> list[Action]:
        if self.held:
            self.holds += 1  # the tick is complete; on_recorded advances it
            return []
        return self._advance(now)

    def on_timer(self, now: float, ready: Callable[[], Readiness]) -> list[Action]:
        """``ready`` is asked only while the graph starts up."""
        if self.finished:
            return []
        if not self.graph_ready:
            started = self._startup(now, ready)
            if self.graph_ready:
                self.recorded_at = now
            return started
        if self.barrier.ready() and self.held:  # complete, waiting for the recorder
            waited = now - max(self.recorded_at, self.published_at)
            if waited <= self.timing.recorder_s:
                return []
            self.recorder_window = None
            return [RecorderLost(self.barrier.tick, self.recorded, waited), *self._advance(now)]
        fault_after = self.timing.fault_s if self.started else self.timing.startup_s
        if now - self.published_at > fault_after and not self.started and (~self.heard).any():
            self.finished = True
            return [StartupFailed(now - self.created_at, self.silent)]
        if now - self.published_at > fault_after:
            new = self.barrier.declare_fault()
            actions: list[Action] = [Fault(tuple(int(i) for i in np.flatnonzero(new)), self.barrier.tick, fault_after)]
            self.published_at = now
            if self.barrier.ready():
                actions += self._advance_unless_held(now)
            return actions
        if now - (self.sent_at or 0.0) > resend_gap(self.timing, self.tick_resends):
            self.resends += 1
            self.tick_resends += 1
            self.sent_at = now
            return [Resend()]
        return []

    def _advance(self, now: float) -> list[Action]:
        u, faulted = self.barrier.pending()
        actions = self._step(now, u, faulted)  # raises: the barrier stays on its tick
        self.barrier.commit()
        self.tick_resends = 0
        self.started = True
        return actions
