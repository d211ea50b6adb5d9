"""Phase-lag compensator of section 7.1: 10x loop gain at low frequency.

C(s) = (s + w_z) / (s + w_p),  w_p = w_z / ratio (ratio = 10, 7.1): gain ``ratio`` at
DC, 1 well above w_z. The paper gives only the 10x gain; DDArm places w_z the classic
way, a decade below the crossover w_c of the position loop Kp* / (s (J s + Kv*))
(``lag_zero(crossover)``; the data file's servo.lag_zero_fraction_of_crossover, an
ASSUMPTION), where it costs ~5 deg of phase at the crossover. Inside the velocity
dead band the velocity loop is open (Kv* -> C) and the compensated loop
J s^3 + (C + J w_p) s^2 + (C w_p + Kp*) s + Kp* w_z must still be stable (Routh:
(C + J w_p)(C w_p + Kp*) > J Kp* w_z; ``stable_in_dead_band``): true for joints 1, 4
and 6 with the zero a decade below w_c (tested), false with it at omega_n / 3.

The lag leaves a slow closed-loop pole near w_z (not at w_p): a trial settles in a few of
its time constants (``slowest_time_constant``), which sets how long the stiffness and
repeatability trials run. As a state: x' = -w_p x + e, output e_c = e + (w_z - w_p) x,
discretised exactly for a sample-and-hold input (x+ = a x + b e). Anti-windup: while the
amplifier is saturated in the direction the compensator pushes, the state is frozen
(conditional integration).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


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


def position_loop_crossover(inertia: float, kv_star: float, kp_star: float) -> float:
    """w_c (rad/s) where |Kp* / (j w (J j w + Kv*))| = 1: J^2 w^4 + Kv*^2 w^2 = Kp*^2."""
    j2 = inertia * inertia
    return math.sqrt((-(kv_star**2) + math.sqrt(kv_star**4 + 4.0 * j2 * kp_star**2)) / (2.0 * j2))


def compensated_loop(inertia: float, damping: float, kp_star: float, lag: LagCompensator) -> np.ndarray:
    """Coefficients of J s^3 + (D + J w_p) s^2 + (D w_p + Kp*) s + Kp* w_z, the loop
    with the lag in the position path and damping D (Kv*, or C inside the dead band)."""
    wz, wp = lag.zero_rad_s, lag.pole_rad_s
    return np.array([inertia, damping + inertia * wp, damping * wp + kp_star, kp_star * wz])


def stable_in_dead_band(inertia: float, back_emf_damping: float, kp_star: float, lag: LagCompensator) -> bool:
    """Routh for the cubic with the velocity loop open (only C damps)."""
    a3, a2, a1, a0 = compensated_loop(inertia, back_emf_damping, kp_star, lag)
    return bool(a2 * a1 > a3 * a0 and min(a3, a2, a1, a0) > 0)


def slowest_time_constant(
    inertia: float, back_emf_damping: float, kv_star: float, kp_star: float, lag: LagCompensator | None
) -> float:
    """1 / the smallest decay rate of the closed loop (with the velocity loop, and
    inside its dead band: the slower of the two); without the lag, of J s^2 + Kv* s + Kp*."""
    if lag is None:
        rates = -np.roots([inertia, kv_star, kp_star]).real
    else:
        rates = np.concatenate(
            [-np.roots(compensated_loop(inertia, d, kp_star, lag)).real for d in (kv_star, back_emf_damping)]
        )
    if not (rates > 0).all():
        raise ValueError("the closed loop is not stable")
    return float(1.0 / rates.min())
