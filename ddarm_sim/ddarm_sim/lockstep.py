"""The lockstep barrier of the plant (pure, no ROS): which commands advance a tick.

At tick k the plant has published the state for t_k; it advances to t_k+1 when every
joint that is not faulted has a valid command stamped k. Commands for other ticks are
ignored and counted; a joint whose command is missing past the fault timeout is
declared faulted and gets the safe input u = 0 until a valid command for the current
tick comes again. The node owns the wall-clock timeouts; this class owns the rules.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np


class Offer(Enum):
    ACCEPTED = "accepted"
    DUPLICATE = "duplicate"        # a second command for the same tick: first one kept
    STALE = "stale"                # stamped for an earlier tick (e.g. answer to a resend)
    FUTURE = "future"              # stamped for a tick not yet published: refused
    NOT_FINITE = "not_finite"
    WRONG_JOINT = "wrong_joint"


@dataclass
class LockstepBarrier:
    n_joints: int = 6
    tick: int = 0
    voltages: np.ndarray = field(default_factory=lambda: np.zeros(6))
    have: np.ndarray = field(default_factory=lambda: np.zeros(6, bool))
    faulted: np.ndarray = field(default_factory=lambda: np.zeros(6, bool))
    counts: dict[str, int] = field(default_factory=dict)

    def offer(self, joint_index: int, tick: int, voltage: float, *,
              expected_joint: int | None = None) -> Offer:
        """Take one servo command; returns what happened to it."""
        outcome = self._classify(joint_index, tick, voltage, expected_joint)
        self.counts[outcome.value] = self.counts.get(outcome.value, 0) + 1
        if outcome is Offer.ACCEPTED:
            self.voltages[joint_index] = voltage
            self.have[joint_index] = True
            self.faulted[joint_index] = False
        return outcome

    def _classify(self, joint_index: int, tick: int, voltage: float,
                  expected_joint: int | None) -> Offer:
        if expected_joint is not None and joint_index != expected_joint:
            return Offer.WRONG_JOINT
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
        return not self.missing.any()

    def declare_fault(self) -> np.ndarray:
        """Mark the joints still missing as faulted; returns the newly faulted mask."""
        new = self.missing.copy()
        self.faulted |= new
        return new

    def advance(self) -> tuple[np.ndarray, np.ndarray]:
        """(u, faulted) to apply for this tick; moves the barrier to the next tick."""
        if not self.ready():
            raise RuntimeError(f"tick {self.tick}: joints {np.flatnonzero(self.missing)} missing")
        u = np.where(self.faulted, 0.0, self.voltages)
        faulted = self.faulted.copy()
        self.tick += 1
        self.have[:] = False
        return u, faulted
