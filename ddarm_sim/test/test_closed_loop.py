"""Closed loop in-process (core only, no ROS): the paper's step responses, speed
limit and feedforward results (sections 5.2, 5.3, 6.2).

Paper values: delay time joint 1 365 ms, joint 4 57 ms, joint 6 82 ms (5.2); the
conclusion says joint 6 "less than 60 ms" and joint 1 "about 350 ms". The asserted
values are DDArm's own: regression values of `ddarm simulate step_joint_<i>` (+-5 %);
ddarm_control/README.md sets them beside the paper's (`make doc-tables`).
"""

from __future__ import annotations

import math

import pytest

from ddarm_description.params import load_arm_params
from ddarm_sim.analysis.metrics import step_metrics, tracking_metrics
from ddarm_sim.runs.scenario import find_scenario, load_scenario
from ddarm_sim.runs.simulate import simulate

PARAMS = load_arm_params()


def run(name: str):
    return simulate(load_scenario(find_scenario(name)))


@pytest.mark.parametrize("joint,delay_ms,settle_ms", [(1, 283.8, 753.0), (4, 58.5, 171.0), (6, 54.0, 149.0)])
def test_step_response_with_damping_factor_095(joint, delay_ms, settle_ms):
    m = step_metrics(run(f"step_joint_{joint}"), joint - 1, start_s=0.05)
    assert m.overshoot_fraction < 0.02
    assert m.delay_time_s * 1e3 == pytest.approx(delay_ms, rel=0.05)
    assert m.settling_time_s * 1e3 == pytest.approx(settle_ms, rel=0.05)


@pytest.mark.parametrize("joint", [4, 6])
def test_large_step_brake_keeps_the_speed_limit_and_does_not_overshoot(joint):
    """Fig. 10 / 5.3 on the full plant (true speed): with the brake a 120 deg step peaks at
    most 2 % above the speed limit and overshoots at most 2 %; without it, it passes the
    limit and overshoots."""
    i = joint - 1
    limit = PARAMS.speed_limit[i]
    braked = step_metrics(run(f"large_step_joint_{joint}_brake"), i, start_s=0.05)
    free = step_metrics(run(f"large_step_joint_{joint}_no_brake"), i, start_s=0.05)
    assert braked.peak_speed_rad_s <= 1.02 * limit
    assert braked.peak_speed_rad_s > 0.9 * limit  # the step does reach the limit
    assert braked.overshoot_fraction <= 0.02
    assert free.peak_speed_rad_s > 1.1 * limit
    assert free.overshoot_fraction > 0.03


@pytest.mark.parametrize("name", ["feedforward_joint_4_full", "two_joints_4_6_full"])
def test_a_reference_within_the_speed_limit_is_never_braked(name):
    """6.2: tracking within the limits is not the brake's business (the Fig. 12/13
    references peak at 157 deg/s, below 180)."""
    tape = run(name)
    assert (abs(tape.reference_velocity) < PARAMS.speed_limit).all()
    assert not tape.brake.any()


@pytest.mark.parametrize("joint", [4, 6])
def test_a_reference_at_the_speed_limit_itself_is_never_braked(joint, tmp_path):
    """A minimum-jerk move of 120 deg in T = 1.875 x 120 deg / limit peaks exactly at the limit."""
    duration = 1.875 * 120.0 / PARAMS.joints[joint - 1].speed_limit_deg_s
    path = tmp_path / "at_the_limit.yaml"
    path.write_text(f"""name: at_the_limit
description: a minimum-jerk 120 deg move whose peak speed is the speed limit
duration_s: 1.8
initial_position_deg: [0.0, 45.0, 0.0, -60.0, 0.0, -60.0]
reference:
  - {{type: point_to_point, joint: joint_{joint}, amplitude_deg: 120.0, start_s: 0.05, duration_s: {duration}}}
feedforward:
  components: full
""")
    tape = simulate(load_scenario(path))
    i = joint - 1
    assert abs(tape.reference_velocity[:, i]).max() == pytest.approx(PARAMS.speed_limit[i], rel=1e-4)
    assert not tape.brake[:, i].any()


def test_feedforward_improves_at_each_step_and_full_is_ten_times_better():
    """Fig. 12's order (the paper's claim), and DDArm's own RMS errors pinned as regression
    values (deg, +-5 %) of `ddarm simulate feedforward_joint_4_<components>` (the speed
    table of ddarm_control/README.md, `make doc-tables`): a change that moves them shows."""
    m = {
        c: tracking_metrics(run(f"feedforward_joint_4_{c}"), 3, from_s=1.0, frequency_hz=1.0)
        for c in ("none", "gravity", "gravity_damping_coulomb", "full")
    }
    rms = [math.degrees(x.rms_error_rad) for x in m.values()]
    assert rms[0] > rms[1] > rms[2] > rms[3]
    assert rms[0] / rms[3] >= 10.0
    assert rms == pytest.approx([7.728, 7.616, 0.835, 0.063], rel=0.05)
    # Fig. 12's panels (the paper: qualitative only; DDArm's thresholds): (a) offset, lag,
    # smaller amplitude; (b) the offset gone; (c) the lag largely gone; (d) coincides
    assert math.degrees(m["none"].phase_lag_rad) > 10.0
    assert abs(m["gravity"].offset_rad) < 0.1 * abs(m["none"].offset_rad)
    assert m["gravity_damping_coulomb"].phase_lag_rad < 0.2 * m["gravity"].phase_lag_rad
    assert math.degrees(m["full"].rms_error_rad) < 0.5 and abs(m["full"].amplitude_ratio - 1) < 0.02
