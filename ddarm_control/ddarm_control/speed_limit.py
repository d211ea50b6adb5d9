"""The speed limit "brake" of section 5.3 (Fig. 7's modified velocity feedback).

Within the normal range the velocity feedback is Kv v. Beyond the knee v_b (the speed
limit itself: 180 deg/s joints 1-4, 360 deg/s joints 5-6; "if the speed exceeds the normal
operating range, the velocity feedback gain is increased", 5.3) the gain is raised by
``brake_factor`` F, so that at a steady speed

    f(v) = Kv (v_b + F (|v| - v_b)) sign(v)          (Fig. 7's curve)

F is chosen so that at v_full, a little above the limit, the braking signal cancels the
largest position signal and leaves a full amplifier input to decelerate:
f(v_full) = u_pos_max + u_max ("the maximum value of the velocity feedback signal is large
enough to cancel the acceleration signal", 5.3). u_pos_max is the range of the
position-error signal (data file: servo.position_signal_range_in_input_ranges).

The paper's circuit is analog; here the servo samples the velocity once a period and
its command acts over the next one, while under a full input the arm gains up to
7.5 deg/s (joint 4) or 28 deg/s (joint 6) per 1 ms period: more than the 2 % of the limit
that the brake may let it pass, so a brake that waits for the reading to pass the knee
is late by a period (measured: joints 4 / 6 reach 5.2 % / 8.5 % over the limit). The brake therefore compares
with the knee the highest speed the joint may reach before its command acts: the reading
plus h (``lookahead_periods``) times its last change, whatever that change's sign (under a
full input the change reverses within a period), less one quantum of the reading (a change
of one quantum may be the quantizer alone, 5.1):

    v_p = |v| + h max(|v - v_prev| - q, 0)
    f   = Kv v + Kv (F - 1) max(v_p - v_b, 0) sign(v)

At a steady speed (v_p = |v|) this is exactly the curve above; a reference within the
limit is never braked (tested up to the limit itself). Knee, v_full and h are ASSUMPTIONs
of the data file (servo.*), each with its reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class SpeedLimit:
    kv: float  # V s/rad, normal velocity gain
    brake_speed: float  # v_b (rad/s): the knee, start of the brake range
    brake_factor: float  # F: gain multiplier beyond v_b
    lookahead_periods: float = 0.0  # h: the brake looks at the speed this many periods ahead
    quantum: float = 0.0  # q (rad/s): one step of the velocity reading

    def predicted(self, v: float, v_prev: float) -> float:
        """v_p: the highest speed the joint may reach before a command acts (>= |v|)."""
        return abs(v) + self.lookahead_periods * max(abs(v - v_prev) - self.quantum, 0.0)

    def feedback(self, v: float, v_prev: float | None = None) -> tuple[float, bool]:
        """(velocity-feedback voltage, brake active) for the measured speed v (and the
        previous period's reading v_prev: None, a steady speed)."""
        excess = (abs(v) if v_prev is None else self.predicted(v, v_prev)) - self.brake_speed
        if not excess > 0:
            return self.kv * v, False
        return self.kv * v + math.copysign(self.kv * (self.brake_factor - 1.0) * excess, v), True


def design_speed_limit(
    kv: float,
    speed_limit: float,
    u_max: float,
    u_pos_max: float,
    knee_fraction: float,
    full_fraction: float,
    lookahead_periods: float,
    quantum: float = 0.0,
) -> SpeedLimit:
    """The brake with its knee at ``knee_fraction`` of the limit and f(v_full) =
    u_pos_max + u_max at v_full = ``full_fraction`` of the limit (F at least 1)."""
    if not full_fraction > knee_fraction:
        raise ValueError(f"the full brake ({full_fraction} of the limit) must lie beyond the knee ({knee_fraction})")
    v_b, v_full = knee_fraction * speed_limit, full_fraction * speed_limit
    factor = ((u_pos_max + u_max) / kv - v_b) / (v_full - v_b)
    return SpeedLimit(kv, v_b, max(1.0, factor), lookahead_periods, quantum)


def no_brake(kv: float) -> SpeedLimit:
    return SpeedLimit(kv, math.inf, 1.0)
