"""Metrics of a run, as pure functions over a Tape (section 5.2, 6.2, 7.1).

Step responses (5.2), all against the response's final value y_f (its last sample), as
the paper defines them: delay time to 50 % of y_f, rise time from 10 % to 90 % of y_f,
settling time to within 5 % of y_f for good, overshoot past y_f as a fraction of the
response's change; the steady-state error is the commanded target minus y_f.
Tracking (6.2): RMS and maximum error, and for a sinusoidal reference the offset,
amplitude ratio and phase lag of the response's fundamental (least squares on
sin/cos at the reference frequency).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ddarm_sim.analysis.tape import Tape


def moving_joints(tape: Tape) -> list[int]:
    """The joints whose reference moves during the run."""
    span = np.nanmax(tape.reference_position, 0) - np.nanmin(tape.reference_position, 0)
    return [j for j in range(6) if span[j] > 1e-9]


@dataclass(frozen=True)
class StepMetrics:
    step_rad: float
    delay_time_s: float  # to 50 % (5.2)
    rise_time_s: float  # 10 % -> 90 %
    settling_time_s: float  # last exit from the +-5 % band (5.2)
    overshoot_fraction: float
    steady_state_error_rad: float
    peak_speed_rad_s: float


def step_metrics(tape: Tape, joint: int, start_s: float, use_truth: bool = True) -> StepMetrics:
    t = tape.time_s
    y = (tape.true_position if use_truth else tape.position)[:, joint]
    r = tape.reference_position[:, joint]
    k0 = int(np.searchsorted(t, start_s - 1e-12))
    y0, target = y[max(k0 - 1, 0)], r[-1]
    step = target - y0
    x = (y - y0) / (y[-1] - y0)  # normalised to the final value: x_f = 1
    after = t >= start_s
    ts, xs = t[after] - start_s, x[after]

    def first_cross(level: float) -> float:
        k = np.flatnonzero(xs >= level)
        if not k.size:
            return math.nan
        i = k[0]
        if i == 0:
            return 0.0
        return ts[i - 1] + (level - xs[i - 1]) / (xs[i] - xs[i - 1]) * (ts[i] - ts[i - 1])

    outside = np.flatnonzero(np.abs(xs - 1.0) > 0.05)
    settling = (
        ts[outside[-1] + 1] if outside.size and outside[-1] + 1 < ts.size else (math.nan if outside.size else 0.0)
    )
    return StepMetrics(
        step_rad=float(step),
        delay_time_s=first_cross(0.5),
        rise_time_s=first_cross(0.9) - first_cross(0.1),
        settling_time_s=float(settling),
        overshoot_fraction=float(max(xs.max() - 1.0, 0.0)),
        steady_state_error_rad=float(target - y[-1]),
        peak_speed_rad_s=float(np.abs(tape.true_velocity[after, joint]).max()),
    )


@dataclass(frozen=True)
class TrackingMetrics:
    rms_error_rad: float
    max_error_rad: float
    offset_rad: float | None = None  # mean response - mean reference
    amplitude_ratio: float | None = None
    phase_lag_rad: float | None = None  # positive: the response lags


def _fundamental(t: np.ndarray, y: np.ndarray, w: float) -> tuple[float, float, float]:
    a = np.column_stack([np.ones_like(t), np.sin(w * t), np.cos(w * t)])
    c, s, co = np.linalg.lstsq(a, y, rcond=None)[0]
    return float(c), float(math.hypot(s, co)), float(math.atan2(co, s))


def tracking_metrics(tape: Tape, joint: int, from_s: float = 0.0, frequency_hz: float | None = None) -> TrackingMetrics:
    sel = tape.time_s >= from_s
    t = tape.time_s[sel]
    y = tape.true_position[sel, joint]
    r = tape.reference_position[sel, joint]
    err = r - y
    rms, mx = float(np.sqrt(np.mean(err**2))), float(np.abs(err).max())
    if frequency_hz is None:
        return TrackingMetrics(rms, mx)
    w = 2 * math.pi * frequency_hz
    cy, ay, py = _fundamental(t, y, w)
    cr, ar, pr = _fundamental(t, r, w)
    lag = (pr - py + math.pi) % (2 * math.pi) - math.pi
    return TrackingMetrics(rms, mx, cy - cr, ay / ar if ar else math.nan, lag)


def saturation_time_s(tape: Tape, joint: int) -> float:
    dt = float(np.median(np.diff(tape.time_s)))
    return float(np.nansum(tape.saturated[:, joint] > 0) * dt)
