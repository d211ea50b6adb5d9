"""Phase-lag compensator of section 7.1: 10x loop gain at low frequency.

C(s) = (s + w_z) / (s + w_p),  w_p = w_z / ratio (ratio = 10, 7.1): gain ``ratio`` at
DC, 1 well above w_z; the crossover is left alone only when w_z sits well below it.
DDArm puts w_z at omega_n / 3 (the data file's servo.lag_zero_fraction_of_natural_frequency,
an ASSUMPTION: closer than a decade, for trials that settle in seconds; the phase it
costs at omega_n is ~15 deg). As a state: x' = -w_p x + e, output
e_c = e + (w_z - w_p) x, discretised exactly for a sample-and-hold input
(x+ = a x + b e). Anti-windup: while the amplifier is saturated in the direction
the compensator pushes, the state is frozen (conditional integration).
"""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class LagCompensator:
    zero_rad_s: float
    ratio: float = 10.0

    def __post_init__(self) -> None:
        if not (self.zero_rad_s > 0 and self.ratio >= 1):
            raise ValueError(f"need zero_rad_s > 0 and ratio >= 1, got {self.zero_rad_s}, {self.ratio}")

    @property
    def pole_rad_s(self) -> float:
        return self.zero_rad_s / self.ratio

    def output(self, x: float, e: float) -> float:
        return e + (self.zero_rad_s - self.pole_rad_s) * x

    def next_state(self, x: float, e: float, dt: float) -> float:
        """Exact update over dt for e held constant."""
        a = math.exp(-self.pole_rad_s * dt)
        return a * x + (1.0 - a) / self.pole_rad_s * e

    def dc_gain(self) -> float:
        """Steady output / input: 1 + (w_z - w_p)/w_p = w_z / w_p."""
        return 1.0 + (self.zero_rad_s - self.pole_rad_s) / self.pole_rad_s
