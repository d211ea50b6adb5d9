"""The metrics on signals whose metrics are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ddarm_sim.analysis.metrics import step_metrics, tracking_metrics
from ddarm_sim.analysis.tape import JOINT_FIELDS, Tape

DT = 1e-4


def tape(t: np.ndarray, y: np.ndarray, r: np.ndarray) -> Tape:
    n = t.size
    cols = {name: np.zeros((n, 6)) for name in JOINT_FIELDS}
    cols["true_position"][:, 0] = cols["position"][:, 0] = y
    cols["true_velocity"][:, 0] = np.gradient(y, t)
    cols["reference_position"][:, 0] = r
    return Tape(t, **cols)


def test_first_order_step_against_the_final_value():
    """y = a (1 - exp(-t/tau)): delay tau ln 2, rise tau ln 9, settling (5 %) tau ln 20, no
    overshoot -- whatever the final value a: here 0.9 of the commanded step (normalising
    to the command would give a delay of tau ln(0.9/0.4) instead)."""
    tau, start = 0.05, 0.1
    t = np.arange(0, 2.0, DT)
    s = np.clip(t - start, 0, None)
    y = 0.9 * 0.2 * (1 - np.exp(-s / tau))
    m = step_metrics(tape(t, y, np.where(t >= start, 0.2, 0.0)), 0, start_s=start)
    assert m.delay_time_s == pytest.approx(tau * math.log(2), abs=DT)
    assert m.rise_time_s == pytest.approx(tau * math.log(9), abs=DT)
    assert m.settling_time_s == pytest.approx(tau * math.log(20), abs=2 * DT)
    assert m.overshoot_fraction == pytest.approx(0.0, abs=1e-9)
    assert m.steady_state_error_rad == pytest.approx(0.1 * 0.2, rel=1e-6)


def test_second_order_overshoot_and_peak():
    """Underdamped zeta: overshoot exp(-pi zeta / sqrt(1 - zeta^2)), peak speed at the
    inflection t = atan(sqrt(1-z^2)/z)/w_d of the response."""
    zeta, wn, start = 0.5, 40.0, 0.0
    wd = wn * math.sqrt(1 - zeta**2)
    t = np.arange(0, 1.5, DT)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t))
    m = step_metrics(tape(t, y, np.ones_like(t)), 0, start_s=start)
    assert m.overshoot_fraction == pytest.approx(math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)), rel=1e-3)
    t_peak_speed = math.atan(math.sqrt(1 - zeta**2) / zeta) / wd
    v_peak = wn / math.sqrt(1 - zeta**2) * math.exp(-zeta * wn * t_peak_speed) * math.sin(wd * t_peak_speed)
    assert m.peak_speed_rad_s == pytest.approx(v_peak, rel=1e-3)


def test_tracking_of_a_sinusoid_of_known_lag_and_gain():
    f, lag_deg, gain = 1.0, 12.0, 0.95
    t = np.arange(0, 4.0, 1e-3)
    r = 0.3 * np.sin(2 * math.pi * f * t)
    y = gain * 0.3 * np.sin(2 * math.pi * f * t - math.radians(lag_deg))
    m = tracking_metrics(tape(t, y, r), 0, from_s=1.0, frequency_hz=f)
    assert math.degrees(m.phase_lag_rad) == pytest.approx(lag_deg, abs=1e-6)
    assert m.amplitude_ratio == pytest.approx(gain, rel=1e-9)
    rms = np.sqrt(np.mean((r - y)[t >= 1.0] ** 2))
    assert m.rms_error_rad == pytest.approx(rms, rel=1e-9)


def test_the_arm_s_picture_of_a_tape_with_holes_uses_the_nearest_complete_rows(tmp_path):
    """A bag that misses ticks gives NaN rows: the keyframes are the nearest whole rows."""
    from ddarm_sim.analysis.animation import frames_from_tape, keyframe_strip

    t = np.arange(100) * 0.01
    y = np.linspace(0.0, 1.0, 100)
    holed = tape(t, y, y)
    holed.true_position[40:60] = np.nan  # 20 ticks lost
    holed.time_s[40:60] = np.nan
    frames = frames_from_tape(holed, np.array([0.0, 0.45, 0.99]))
    assert all(np.isfinite(p).all() for p in frames.arm)
    whole = frames_from_tape(tape(t, y, y), np.array([0.39]))
    assert np.array_equal(frames.arm[1], whole.arm[0])  # 0.45 s -> the row at 0.39 s
    assert keyframe_strip(holed, tmp_path / "arm.png", "holes", count=3).exists()


def test_a_response_still_moving_when_the_run_ends_has_not_settled():
    """A first-order response cut at 74 % of its step (t = 1.35 tau after it): measured
    against its last sample it would seem to settle in 0.16 tau; it has not settled, so
    no rise or settling time, and the delay is to 50 % of the target, tau ln 2."""
    tau, start = 0.05, 0.1
    end = start - tau * math.log(1 - 0.74)
    t = np.arange(0, end, DT)
    s = np.clip(t - start, 0, None)
    y = 0.2 * (1 - np.exp(-s / tau))
    m = step_metrics(tape(t, y, np.where(t >= start, 0.2, 0.0)), 0, start_s=start)
    assert not m.settled
    assert math.isnan(m.rise_time_s) and math.isnan(m.settling_time_s)
    assert m.delay_time_s == pytest.approx(tau * math.log(2), abs=DT)
    assert m.final_rad == pytest.approx(0.74 * 0.2, rel=1e-3) and m.target_rad == 0.2


def test_a_response_at_rest_past_its_target_reports_the_overshoot_past_the_target():
    """A critically damped response that comes to rest 18 % past a 10 deg target (1.8
    deg): no overshoot past its own final value, 18 % past the target, settled, and a
    steady-state error of -1.8 deg."""
    wn, start = 40.0, 0.1
    t = np.arange(0, 1.5, DT)
    s = np.clip(t - start, 0, None)
    target = math.radians(10.0)
    y = 1.18 * target * (1 - (1 + wn * s) * np.exp(-wn * s))
    m = step_metrics(tape(t, y, np.where(t >= start, target, 0.0)), 0, start_s=start)
    assert m.settled
    assert m.overshoot_fraction == pytest.approx(0.0, abs=1e-9)
    assert m.overshoot_past_target_fraction == pytest.approx(0.18, abs=1e-3)
    assert math.degrees(m.steady_state_error_rad) == pytest.approx(-1.8, abs=1e-3)


def test_the_report_says_a_run_has_not_settled_in_words_and_in_json_and_csv(tmp_path):
    import csv
    import json

    from ddarm_sim.analysis.report import report_rows, write_metrics

    tau, start = 0.05, 0.1
    t = np.arange(0, start + 0.05, 1e-3)
    y = 0.2 * (1 - np.exp(-np.clip(t - start, 0, None) / tau))
    rows = report_rows(tape(t, y, np.where(t >= start, 0.2, 0.0)))
    write_metrics(dict(rows), tmp_path)
    metrics = json.loads((tmp_path / "metrics.json").read_text())["joint_1"]
    assert metrics["settled"] is False and metrics["settling_time_ms"] is None and metrics["target_deg"] > 11
    with open(tmp_path / "metrics.csv", newline="") as f:
        table = {(r["joint"], r["metric"]): r["value"] for r in csv.DictReader(f)}
    assert table[("joint_1", "settled")] == "False" and table[("joint_1", "settling_time_ms")] == ""
    assert set(table) == {("joint_1", k) for k in metrics}
    assert float(table[("joint_1", "target_deg")]) == metrics["target_deg"]  # every digit, as in the JSON
