"""Mechanical end stops at the ends of the movable ranges (section 2).

A stiff, damped spring acts only while a joint is past its range; the damping only
resists motion into the stop, so the stop never pulls the joint back in (ASSUMPTION,
data file ``end_stops``).
"""

from __future__ import annotations

import numpy as np


def end_stop_torque(
    q: np.ndarray, qd: np.ndarray, lower: np.ndarray, upper: np.ndarray, k: np.ndarray, b: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(torque, engaged mask) of the stops at configuration q, velocity qd."""
    if not ((q > upper).any() or (q < lower).any()):  # the usual case: inside the range
        return np.zeros_like(q), np.zeros(q.shape, bool)
    over = q - upper
    under = q - lower
    tau = np.zeros_like(q)
    hi = over > 0
    lo = under < 0
    tau = np.where(hi, -k * over - b * np.maximum(qd, 0.0), tau)
    tau = np.where(lo, -k * under - b * np.minimum(qd, 0.0), tau)
    # a spring-damper can only push out of the stop
    tau = np.where(hi, np.minimum(tau, 0.0), np.where(lo, np.maximum(tau, 0.0), tau))
    return tau, hi | lo
