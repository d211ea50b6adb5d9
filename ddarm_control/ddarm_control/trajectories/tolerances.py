"""A FollowJointTrajectory goal's tolerances and how a goal ends, ROS-free (the trajectory
node's action server, nodes/trajectory_action.py, is their adapter).

The rules are ros2_controllers' joint_trajectory_controller's (Jazzy):
- a tolerance of 0 takes the server's default, -1 is "not checked";
- while the trajectory runs (from its start tick to its last), each joint's |error| of
  position, velocity, acceleration must stay within its path tolerance, else the goal
  aborts with PATH_TOLERANCE_VIOLATED;
- from the trajectory's last tick the goal succeeds as soon as every joint is within its
  goal tolerance (and moves slower than the stopped-velocity tolerance); it aborts with
  GOAL_TOLERANCE_VIOLATED if that has not happened ``goal_time`` after the last tick.

DDArm's defaults (``default_goal_tolerance``): not the JTC's 0 (which never checks), but
what the paper's servo reaches at rest: the Coulomb friction it must hold against, over
its position gain, f_c / (K* Kp), plus an encoder step, twice over.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: the JTC's special values of a JointTolerance field
DEFAULT, NOT_CHECKED = 0.0, -1.0


@dataclass(frozen=True)
class Tolerance:
    """One joint's tolerance of position (rad), velocity (rad/s), acceleration (rad/s^2);
    math.inf: not checked."""

    position: float = math.inf
    velocity: float = math.inf
    acceleration: float = math.inf


def merged(default: Tolerance, position: float, velocity: float, acceleration: float) -> Tolerance:
    """A goal's JointTolerance over the server's default: 0 keeps the default, -1 is not
    checked, a positive value replaces it; anything else (negative, NaN) is a ValueError."""

    def one(given: float, fallback: float, what: str) -> float:
        if given == DEFAULT:
            return fallback
        if given == NOT_CHECKED:
            return math.inf
        if not (given > 0 and math.isfinite(given)):
            raise ValueError(f"a {what} tolerance must be > 0, 0 (the default) or -1 (not checked), got {given}")
        return given

    return Tolerance(
        one(position, default.position, "position"),
        one(velocity, default.velocity, "velocity"),
        one(acceleration, default.acceleration, "acceleration"),
    )


#: per-joint numbers: a list, or the data file's arrays
Floats = Sequence[float] | np.ndarray


def default_goal_tolerance(coulomb_nm: Floats, kstar: Floats, kp: Floats, encoder_step: Floats) -> list[Tolerance]:
    """Each joint's default goal tolerance of position: twice what the servo's static
    accuracy allows at rest (f_c / (K* Kp) + one encoder step, the bound of
    tests/test_user_trajectory.py)."""
    return [
        Tolerance(position=2.0 * (fc / (k * p) + step)) for fc, k, p, step in zip(coulomb_nm, kstar, kp, encoder_step)
    ]


def violation(
    names: Sequence[str],
    tolerances: Sequence[Tolerance],
    error_position: np.ndarray,
    error_velocity: np.ndarray,
    error_acceleration: np.ndarray | None = None,
) -> str:
    """The first tolerance an error breaks, in words ("joint_4 position error 0.0123 rad
    beyond its tolerance 0.01 rad"), or "" when none is."""
    fields = [("position", error_position, "rad"), ("velocity", error_velocity, "rad/s")]
    if error_acceleration is not None:
        fields.append(("acceleration", error_acceleration, "rad/s^2"))
    for i, name in enumerate(names):
        for what, error, unit in fields:
            limit = getattr(tolerances[i], what)
            if abs(float(error[i])) > limit:
                return f"{name} {what} error {float(error[i]):.4g} {unit} beyond its tolerance {limit:.4g} {unit}"
    return ""


@dataclass(frozen=True)
class GoalCheck:
    """A running goal's ticks and tolerances: ``end_tick`` is its trajectory's last tick,
    ``goal_ticks`` how long after it the goal may take to settle."""

    start_tick: int
    end_tick: int
    goal_ticks: int
    path: tuple[Tolerance, ...]
    goal: tuple[Tolerance, ...]
    stopped_velocity: float


def judge(
    check: GoalCheck,
    names: Sequence[str],
    tick: int,
    error_position: np.ndarray,
    error_velocity: np.ndarray,
    velocity: np.ndarray,
) -> tuple[str, str] | None:
    """How the goal stands at ``tick`` given the errors (reference - measured) and the
    measured velocity: None while it runs, else (outcome, reason) with outcome one of
    "succeeded", "path_tolerance_violated", "goal_tolerance_violated"."""
    if tick < check.end_tick:
        if tick >= check.start_tick:
            reason = violation(names, check.path, error_position, error_velocity)
            if reason:
                return "path_tolerance_violated", reason
        return None
    reason = violation(names, check.goal, error_position, error_velocity)
    if not reason:
        moving = [n for n, v in zip(names, velocity) if abs(float(v)) > check.stopped_velocity]
        reason = f"{', '.join(moving)} still moving (faster than {check.stopped_velocity:g} rad/s)" if moving else ""
    if not reason:
        return "succeeded", f"within the goal tolerances at tick {tick}"
    if tick >= check.end_tick + check.goal_ticks:
        return "goal_tolerance_violated", f"{reason} at tick {tick}, {check.goal_ticks} ticks after the end"
    return None
