"""Metrics of a run, as pure functions over a Tape (section 5.2, 6.2, 7.1).

Step responses (5.2) know their commanded target r_f (the reference's last value) and
the response's final value y_f (its last sample). A response has settled unless the run
ended while it was still on its way: outside the 5 % band of the step around r_f and
moving towards r_f fast enough to cover that band in the time it has had (then its last
sample is no final value). Settled, its times are the paper's, against
y_f: delay time to 50 % of y_f, rise time from 10 % to 90 % of y_f, settling time to
within 5 % of y_f for good (a response at rest away from the target keeps them, with its
steady-state error beside them). Not settled, there is no rise or settling time to give
(NaN) and the delay time is to 50 % of r_f. Overshoot is given both ways: past y_f (the paper's) and
past r_f, each as a fraction of the step; the steady-state error is r_f - y_f.
Tracking (6.2): RMS and maximum error, and for a sinusoidal reference the offset,
amplitude ratio and phase lag of the response's fundamental (least squares on
sin/cos at the reference frequency).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ddarm_description.errors import DDArmError
from ddarm_sim.analysis.tape import Tape


class MetricsError(DDArmError):
    """A metric asked of a run that cannot have it (a step metric without a step)."""


#: a step metric needs a step: below this (rad, far below an encoder's step) there is none
MIN_STEP_RAD = 1e-9
#: the settling band, a fraction of the response's change (5.2, "within 5 %")
SETTLING_BAND = 0.05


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
    overshoot_fraction: float  # past the final value y_f (the paper's)
    steady_state_error_rad: float
    peak_speed_rad_s: float
    target_rad: float = math.nan  # r_f, the commanded final value
    final_rad: float = math.nan  # y_f, the response's last sample
    overshoot_past_target_fraction: float = 0.0
    settled: bool = True  # the run did not end with the response on its way to r_f


def step_metrics(tape: Tape, joint: int, start_s: float, use_truth: bool = True) -> StepMetrics:
    t = tape.time_s
    y = (tape.true_position if use_truth else tape.position)[:, joint]
    r = tape.reference_position[:, joint]
    k0 = int(np.searchsorted(t, start_s - 1e-12))
    y0, target, final = y[max(k0 - 1, 0)], r[-1], y[-1]
    step = target - y0
    after = t >= start_s
    if not abs(step) > MIN_STEP_RAD or not math.isfinite(step):
        raise MetricsError(f"joint {joint + 1}: no step to measure (the reference ends where the response starts)")
    if not after.any():
        raise MetricsError(f"joint {joint + 1}: no sample at or after the step's start ({start_s:g} s)")
    ts = t[after] - start_s
    v_end = float(tape.true_velocity[-1, joint])
    sign = math.copysign(1.0, step)
    towards_target = max(v_end * math.copysign(1.0, target - final), 0.0)
    # a response that ends where it started (to within 1e-9 of the step) has no final value
    # to measure against
    moved = abs(final - y0) > 1e-9 * abs(step)
    settled = moved and bool(_settled(target, final, step, towards_target, float(ts[-1])))
    x = (y - y0) / ((final if settled else target) - y0)  # x_f = 1, or x = 1 at the target
    xs = x[after]
    past_target = float(max(((y[after] - target) * sign).max() / abs(step), 0.0)) if step else 0.0
    if settled:  # the paper's: past y_f, as a fraction of the response's change
        overshoot = float(max(xs.max() - 1.0, 0.0))
    else:
        overshoot = float(max(((y[after] - final) * sign).max() / abs(step), 0.0)) if step else 0.0

    def first_cross(level: float) -> float:
        k = np.flatnonzero(xs >= level)
        if not k.size:
            return math.nan
        i = k[0]
        if i == 0:
            return 0.0
        return ts[i - 1] + (level - xs[i - 1]) / (xs[i] - xs[i - 1]) * (ts[i] - ts[i - 1])

    outside = np.flatnonzero(np.abs(xs - 1.0) > SETTLING_BAND)
    settling = (
        ts[outside[-1] + 1] if outside.size and outside[-1] + 1 < ts.size else (math.nan if outside.size else 0.0)
    )
    return StepMetrics(
        step_rad=float(step),
        delay_time_s=first_cross(0.5),
        rise_time_s=first_cross(0.9) - first_cross(0.1) if settled else math.nan,
        settling_time_s=float(settling) if settled else math.nan,
        overshoot_fraction=overshoot,
        steady_state_error_rad=float(target - final),
        peak_speed_rad_s=float(np.abs(tape.true_velocity[after, joint]).max()),
        target_rad=float(target),
        final_rad=float(final),
        overshoot_past_target_fraction=past_target,
        settled=settled,
    )


def _settled(target: float, final: float, step: float, speed_to_target: float, elapsed_s: float) -> bool:
    """Whether the run's last sample is a final value: the response is within the
    settling band of the target, or no longer on its way there (moving towards it at a
    speed that would not cover the band in the time the response has had so far)."""
    if abs(target - final) <= SETTLING_BAND * abs(step):
        return True
    return speed_to_target * elapsed_s <= SETTLING_BAND * abs(step)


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
