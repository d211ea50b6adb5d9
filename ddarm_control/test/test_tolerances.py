"""A FollowJointTrajectory goal's tolerances and outcome (trajectories/tolerances.py),
against the joint_trajectory_controller's rules written out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ddarm_control.controller import ControllerSpec, servo_config
from ddarm_control.trajectories.tolerances import GoalCheck, Tolerance, default_goal_tolerance, judge, merged
from ddarm_description.params import load_arm_params

NAMES = ["a", "b"]
DEFAULT = Tolerance(0.01, 0.1, math.inf)


def test_a_zero_keeps_the_default_minus_one_unchecks_and_a_bad_value_is_refused():
    assert merged(DEFAULT, 0.0, 0.0, 0.0) == DEFAULT
    assert merged(DEFAULT, -1.0, 0.5, 0.0) == Tolerance(math.inf, 0.5, math.inf)
    for bad in (-0.5, math.nan, math.inf):
        with pytest.raises(ValueError, match="tolerance must be > 0"):
            merged(DEFAULT, bad, 0.0, 0.0)


CHECK = GoalCheck(
    start_tick=100,
    end_tick=1100,
    goal_ticks=50,
    path=(Tolerance(0.05), Tolerance()),
    goal=(Tolerance(0.01), Tolerance(0.01)),
    stopped_velocity=0.01,
)
ZERO = np.zeros(2)


def test_path_tolerances_hold_while_the_trajectory_runs_and_not_before():
    big = np.array([0.06, 0.0])
    assert judge(CHECK, NAMES, 50, big, ZERO, ZERO) is None  # before its start: the old reference's
    kind, reason = judge(CHECK, NAMES, 500, big, ZERO, ZERO)
    assert kind == "path_tolerance_violated" and reason.startswith("a position error 0.06")
    assert judge(CHECK, NAMES, 500, np.array([0.0, 5.0]), ZERO, ZERO) is None  # b: not checked


def test_the_goal_succeeds_within_its_tolerances_at_rest_and_times_out_otherwise():
    assert judge(CHECK, NAMES, 1100, ZERO, ZERO, ZERO)[0] == "succeeded"
    off = np.array([0.0, 0.02])
    assert judge(CHECK, NAMES, 1100, off, ZERO, ZERO) is None  # goal_time to settle
    assert judge(CHECK, NAMES, 1149, off, ZERO, ZERO) is None
    kind, reason = judge(CHECK, NAMES, 1150, off, ZERO, ZERO)
    assert kind == "goal_tolerance_violated" and "b position error 0.02" in reason
    moving = np.array([0.0, 0.5])
    assert judge(CHECK, NAMES, 1100, ZERO, ZERO, moving) is None  # on target but not stopped
    assert "b still moving" in judge(CHECK, NAMES, 1150, ZERO, ZERO, moving)[1]


def test_the_default_goal_tolerance_is_twice_the_servo_s_static_accuracy():
    arm = load_arm_params()
    servos = [servo_config(arm, ControllerSpec(), j, np.zeros(6)) for j in arm.joint_names]
    tol = default_goal_tolerance(
        arm.coulomb_friction, [c.kstar for c in servos], [c.kp for c in servos], arm.encoder_step
    )
    # joint 4 by hand: f_c / (K* Kp) + one encoder step, doubled
    c = servos[3]
    assert tol[3].position == pytest.approx(2 * (arm.coulomb_friction[3] / (c.kstar * c.kp) + arm.encoder_step[3]))
    # never tighter than the encoders see, and within a couple of degrees (joint 1, whose
    # low gain holds it least stiffly against its friction, about 1.4 deg)
    assert all(2 * step < t.position < math.radians(2.0) for t, step in zip(tol, arm.encoder_step))
