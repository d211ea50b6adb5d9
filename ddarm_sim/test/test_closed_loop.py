"""Closed loop in-process (core only, no ROS): the paper's step responses, speed
limit and feedforward results (sections 5.2, 5.3, 6.2).

Paper values: delay time joint 1 365 ms, joint 4 57 ms, joint 6 82 ms (5.2); the
conclusion says joint 6 "less than 60 ms" and joint 1 "about 350 ms". The asserted
values are DDArm's own: regression values of `ddarm simulate step_joint_<i>` (+-5 %);
ddarm_control/README.md sets them beside the paper's (`make doc-tables`).
"""
from __future__ import annotations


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
    i = joint - 1
    limit = PARAMS.speed_limit[i]
    braked = step_metrics(run(f"large_step_joint_{joint}_brake"), i, start_s=0.05)
    free = step_metrics(run(f"large_step_joint_{joint}_no_brake"), i, start_s=0.05)
    assert braked.peak_speed_rad_s < limit
    assert braked.overshoot_fraction < 0.01
    assert free.peak_speed_rad_s > limit
    assert free.overshoot_fraction > 0.03


def test_feedforward_improves_at_each_step_and_full_is_ten_times_better():
    rms = [tracking_metrics(run(f"feedforward_joint_4_{c}"), 3, from_s=1.0, frequency_hz=1.0).rms_error_rad
           for c in ("none", "gravity", "gravity_damping_coulomb", "full")]
    assert rms[0] > rms[1] > rms[2] > rms[3]
    assert rms[0] / rms[3] >= 10.0
