"""A user's waypoints as a reference (ROS-free): interpolation by the fields the
waypoints give (``interpolate_waypoints``), the reference that takes over from the one
being followed (``follow_on``), and the trajectory node's take-over guard: the fence that
holds the servos at the start tick, its lifting and the joined reference (``fence``,
``resumed``, ``joined``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .reference import Sampled, WindowSchedule


def warm_up() -> None:
    """Import and run once what a user's trajectory needs (scipy.interpolate takes about
    half a second to import), so a node that takes trajectories pays it when it starts,
    not while the graph runs on towards the start tick of the first one."""
    times = np.array([0.0, 1.0])
    points = np.zeros((2, 1))
    for velocities, accelerations in ((None, None), (points, None), (points, points)):
        interpolate_waypoints(times, points, velocities, times, accelerations=accelerations)


def shape_preserving_slopes(times: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """The slope at each waypoint of a monotone piecewise cubic (Fritsch and Carlson,
    1980, as scipy's PchipInterpolator): zero where the waypoints turn (a local extremum
    or a flat step), otherwise the weighted harmonic mean of the neighbouring secants.
    With these slopes a Hermite cubic stays within its two waypoints on every interval."""
    from scipy.interpolate import PchipInterpolator

    return PchipInterpolator(times, positions, axis=0).derivative()(times)


def interpolate_waypoints(
    times: np.ndarray,
    positions: np.ndarray,
    velocities: np.ndarray | None,
    t: np.ndarray,
    start_velocity: np.ndarray | None = None,
    accelerations: np.ndarray | None = None,
    start_acceleration: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity and acceleration through waypoints at the times ``t``, by the
    fields the waypoints give (one row per waypoint):

    - positions only: a shape-preserving cubic (``shape_preserving_slopes``): continuous
      velocity, and on each interval the reference stays between its two waypoints, so
      it never overshoots one (a global spline through 30 and 0 deg went to 34 deg). It
      starts with ``start_velocity`` (default 0: from rest the bound holds everywhere) and
      ends at rest. joint_trajectory_controller interpolates positions-only points
      linearly instead: its velocity jumps at each waypoint, which asks the drives for an
      impulse of torque (eq. 18) and the speed-limit brake (5.3) for a step;
    - with velocities: the cubic Hermite through positions and velocities;
    - with velocities and accelerations: the quintic Hermite through all three
      (``start_acceleration`` at the first waypoint when the first row is the start).

    Either way the reference ends at the last waypoint: from the last time on it holds
    that position with zero velocity and acceleration (as joint_trajectory_controller
    holds the last point).
    """
    from scipy.interpolate import BPoly, CubicHermiteSpline

    times = np.asarray(times, dtype=float)
    positions = np.asarray(positions, dtype=float)
    t = np.asarray(t, dtype=float)
    n_cols = positions.shape[1]
    if len(times) == 1:
        n = t.size
        return np.tile(positions[0], (n, 1)), np.zeros((n, n_cols)), np.zeros((n, n_cols))
    if velocities is None:
        slopes = shape_preserving_slopes(times, positions)
        slopes[0] = 0.0 if start_velocity is None else np.asarray(start_velocity, dtype=float)
        slopes[-1] = 0.0
        spline = CubicHermiteSpline(times, positions, slopes, axis=0)
    elif accelerations is None:
        spline = CubicHermiteSpline(times, positions, np.asarray(velocities, dtype=float), axis=0)
    else:
        spline = BPoly.from_derivatives(
            times,
            np.stack([positions, np.asarray(velocities, dtype=float), np.asarray(accelerations, dtype=float)], axis=1),
        )
    inside = np.clip(t, times[0], times[-1])
    q, qd, qdd = spline(inside), spline.derivative(1)(inside), spline.derivative(2)(inside)
    after = t >= times[-1]
    q[after] = positions[-1]
    qd[after] = 0.0
    qdd[after] = 0.0
    return q, qd, qdd


def held(sample, first_tick: int, end_tick: int, start_tick: int, num_samples: int) -> Sampled:
    """Ticks start_tick .. + num_samples - 1 of a reference spanning first_tick .. end_tick
    (``sample(start, n)``), held at its first sample before it and at its last after it."""
    ticks = np.clip(np.arange(start_tick, start_tick + num_samples), first_tick, end_tick)
    lo = int(ticks[0])
    part = sample(lo, int(ticks[-1]) - lo + 1)
    rows = ticks - lo
    return Sampled(start_tick, part.period_s, part.position[rows], part.velocity[rows], part.acceleration[rows])


def fence(sample, schedule: WindowSchedule, now: int, start_tick: int) -> Sampled:
    """The reference of ``schedule`` (``sample(start, n)``) from ``now`` to the tick
    before ``start_tick`` only, as a window of a reference that goes on: a servo that
    holds it answers up to ``start_tick - 1`` and waits at ``start_tick`` for the next
    window (the trajectory node's guard while it makes a new reference from there)."""
    before = held(sample, schedule.first, schedule.end, now, start_tick - now)
    return dataclasses.replace(before, end_tick=max(schedule.end, start_tick))


def resumed(sample, schedule: WindowSchedule, now: int) -> Sampled:
    """The reference of ``schedule`` again from ``now`` to the end of the window it last
    sent (its last sample held after its end): what lifts a ``fence``."""
    w_start = schedule.first + max(schedule.sent, 0) * schedule.size
    w_end = min(w_start + schedule.size + schedule.overlap - 1, schedule.end)
    rows = held(sample, schedule.first, schedule.end, now, max(w_end, now) - now + 1)
    return dataclasses.replace(rows, end_tick=max(schedule.end, rows.last_tick))


def follow_on(
    current: Sampled,
    start_tick: int,
    times_s: np.ndarray,
    positions: np.ndarray,
    velocities: np.ndarray | None,
    accelerations: np.ndarray | None = None,
) -> Sampled:
    """A user's waypoints as the reference that takes over from ``current`` at
    ``start_tick``: it starts where (and as fast as) ``current`` is there, then goes
    through the waypoints (``interpolate_waypoints``), sampled at the ticks from the start.
    A first waypoint at time 0 is moved to the first tick after the start."""
    row = current.index(start_tick)
    here, moving, speeding = current.position[row], current.velocity[row], current.acceleration[row]
    times = np.concatenate([[0.0], times_s + (0.0 if times_s[0] > 0 else current.period_s)])
    points = np.vstack([here, positions])
    speeds = np.vstack([moving, velocities]) if velocities is not None else None
    accels = np.vstack([speeding, accelerations]) if velocities is not None and accelerations is not None else None
    t = np.arange(int(np.ceil(times[-1] / current.period_s)) + 1) * current.period_s
    q, qd, qdd = interpolate_waypoints(times, points, speeds, t, start_velocity=moving, accelerations=accels)
    return Sampled(start_tick, current.period_s, q, qd, qdd)


def departure(
    sample,
    schedule: WindowSchedule,
    start_tick: int,
    times_s: np.ndarray,
    positions: np.ndarray,
    velocities: np.ndarray | None,
    accelerations: np.ndarray | None = None,
) -> Sampled:
    """A user's waypoints as the reference that departs at ``start_tick`` from the one
    ``schedule`` publishes (``sample(start, n)``; held before its first tick and after
    its last): ``follow_on`` from where that reference is at the start tick."""
    there = held(sample, schedule.first, schedule.end, start_tick, 1)
    return follow_on(there, start_tick, times_s, positions, velocities, accelerations)


def joined(before: Sampled, after: Sampled) -> Sampled:
    """``before``'s samples (a window, a fence: its end tick aside) and then ``after``'s,
    which begin at the tick after ``before``'s last row: one reference."""
    last = before.start_tick + before.num_samples - 1
    if after.start_tick != last + 1:
        raise ValueError(f"cannot join samples ending at tick {last} to samples from {after.start_tick}")
    return Sampled(
        before.start_tick,
        before.period_s,
        np.vstack([before.position, after.position]),
        np.vstack([before.velocity, after.velocity]),
        np.vstack([before.acceleration, after.acceleration]),
    )
