"""The speed limit "brake" of section 5.3 (Fig. 7's modified velocity feedback).

Within the normal range |v| <= v_b the velocity feedback is Kv v. Beyond it the gain
is raised by ``brake_factor``: f(v) = Kv (v_b + F (|v| - v_b)) sign(v). F is chosen
so that at the speed limit (180 deg/s joints 1-4, 360 deg/s joints 5-6) the braking
signal cancels the largest position signal and leaves a full amplifier input to
decelerate: f(v_lim) = u_pos_max + u_max ("the maximum value of the velocity
feedback signal is large enough to cancel the acceleration signal", 5.3). u_pos_max
is the range of the position-error signal (ASSUMPTION in the data file: servo.
position_signal_range_in_input_ranges, 4 amplifier input ranges). So past the limit the net input
decelerates the joint whatever the error, and a large step settles without
overshoot; without the brake the velocity reading saturates at full scale (256 or
512 deg/s) and cannot hold the joint back. v_b is ``normal_fraction`` of the limit (the
data file's servo.brake_knee_fraction_of_speed_limit, 0.8).
"""
from __future__ import annotations

from dataclasses import dataclass

import math


@dataclass(frozen=True)
class SpeedLimit:
    kv: float                 # V s/rad, normal velocity gain
    brake_speed: float        # v_b (rad/s): start of the brake range
    brake_factor: float       # F: gain multiplier beyond v_b

    def feedback(self, v: float) -> tuple[float, bool]:
        """(velocity-feedback voltage, brake active) for a measured speed v."""
        a = abs(v)
        if a <= self.brake_speed:
            return self.kv * v, False
        return math.copysign(self.kv * (self.brake_speed + self.brake_factor * (a - self.brake_speed)), v), True


def design_speed_limit(kv: float, speed_limit: float, u_max: float, u_pos_max: float,
                       normal_fraction: float) -> SpeedLimit:
    """The brake with f(speed_limit) = u_pos_max + u_max (at least the normal gain)."""
    v_b = normal_fraction * speed_limit
    factor = ((u_pos_max + u_max) / kv - v_b) / (speed_limit - v_b)
    return SpeedLimit(kv, v_b, max(1.0, factor))


def no_brake(kv: float) -> SpeedLimit:
    return SpeedLimit(kv, math.inf, 1.0)
