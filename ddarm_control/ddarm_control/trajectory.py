"""Reference trajectories, sampled at the plant's ticks (ROS-free).

A ``Reference`` is a base configuration plus per-joint segments that add to it:
step (5.2, Fig. 9-10), sinusoid (6.2, Figs. 12-13), ramp (Fig. 8's slow motion) and
smooth point-to-point motion (quintic minimum-jerk, sized so that the peak speed and
acceleration stay within the limits). ``sample(ticks, period)`` gives position,
velocity and acceleration that are consistent (analytic derivatives), at exactly the
tick times t_k = k * period, so every consumer sees the same numbers.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from ddarm_description.params import ArmParams
from ddarm_description.strict_yaml import load_dataclass, read_yaml

#: a run's reference is sampled (and checked, and its feedforward computed) this many
#: ticks at a time by ``ddarm simulate`` and the scenario checks: 8.2 s at 1 kHz, 1.2 MB of
#: samples, so the memory a run needs does not grow with its length. Any size gives the
#: same bits (each sample is computed from its own tick time alone; tested).
WINDOW_TICKS = 8192
#: the graph's windows overlap by this share of a window (2048 ticks, 2 s at 1 kHz, for
#: WINDOW_TICKS): a consumer that holds only the latest window still has the ticks after it
#: while the next window is on its way
WINDOW_OVERLAP = 0.25


def window_overlap(window_ticks: int) -> int:
    return int(window_ticks * WINDOW_OVERLAP)


#: minimum-jerk s(x) = 10x^3 - 15x^4 + 6x^5: peak s' = 1.875, peak |s''| = 5.7735
MIN_JERK_PEAK_SPEED = 1.875
MIN_JERK_PEAK_ACCEL = 10.0 / math.sqrt(3.0)


@dataclass(frozen=True)
class Step:
    joint: int
    amplitude_rad: float
    start_s: float = 0.0

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q = np.where(t >= self.start_s, self.amplitude_rad, 0.0)
        return q, np.zeros_like(t), np.zeros_like(t)


@dataclass(frozen=True)
class Sinusoid:
    joint: int
    amplitude_rad: float
    frequency_hz: float
    offset_rad: float = 0.0
    phase_rad: float = 0.0
    start_s: float = 0.0

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w = 2.0 * math.pi * self.frequency_hz
        tau = np.maximum(t - self.start_s, 0.0)
        on = t >= self.start_s
        arg = w * tau + self.phase_rad
        q = self.offset_rad + self.amplitude_rad * np.sin(arg)
        qd = np.where(on, self.amplitude_rad * w * np.cos(arg), 0.0)
        qdd = np.where(on, -self.amplitude_rad * w * w * np.sin(arg), 0.0)
        return q, qd, qdd


@dataclass(frozen=True)
class Ramp:
    joint: int
    speed_rad_s: float
    start_s: float = 0.0
    stop_s: float = math.inf

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        tau = np.clip(t, self.start_s, self.stop_s) - self.start_s
        moving = (t >= self.start_s) & (t < self.stop_s)
        return self.speed_rad_s * tau, np.where(moving, self.speed_rad_s, 0.0), np.zeros_like(t)


@dataclass(frozen=True)
class PointToPoint:
    """Minimum-jerk motion by ``delta_rad`` starting at ``start_s``."""

    joint: int
    delta_rad: float
    start_s: float
    duration_s: float

    @staticmethod
    def fastest(joint: int, delta_rad: float, start_s: float, max_speed: float, max_accel: float) -> PointToPoint:
        """The shortest duration whose peak speed and acceleration are within limits."""
        d = abs(delta_rad)
        duration = max(MIN_JERK_PEAK_SPEED * d / max_speed, math.sqrt(MIN_JERK_PEAK_ACCEL * d / max_accel), 1e-3)
        return PointToPoint(joint, delta_rad, start_s, duration)

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        T = self.duration_s
        x = np.clip((t - self.start_s) / T, 0.0, 1.0)
        inside = (t > self.start_s) & (t < self.start_s + T)
        s = x**3 * (10 - 15 * x + 6 * x * x)
        sd = 30 * x**2 * (1 - x) ** 2 / T
        sdd = 60 * x * (1 - x) * (1 - 2 * x) / T**2
        d = self.delta_rad
        return d * s, np.where(inside, d * sd, 0.0), np.where(inside, d * sdd, 0.0)


Segment = Step | Sinusoid | Ramp | PointToPoint


def window_row(start_tick: int, num_samples: int, end_tick: int, tick: int) -> int | None:
    """The row of ``tick`` in a window of samples start_tick .. start_tick + n - 1 of a
    reference whose last sample is at ``end_tick``: before the window its first row, after
    the reference's end its last row (it holds), None for a tick the window does not reach
    while the reference goes on (its next window is due)."""
    row = tick - start_tick
    if row < 0:
        return 0
    if row < num_samples:
        return row
    return num_samples - 1 if start_tick + num_samples - 1 >= end_tick else None


@dataclass(frozen=True)
class Sampled:
    """A reference sampled at ticks start_tick .. start_tick + n - 1 (arrays n x 6): the
    whole reference, or one window of it when ``end_tick`` (the tick of the reference's
    last sample) is beyond this window's last tick."""

    start_tick: int
    period_s: float
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    end_tick: int | None = None  # None: this window's own last tick (the whole reference)

    @property
    def num_samples(self) -> int:
        return self.position.shape[0]

    @property
    def last_tick(self) -> int:
        """The tick of the reference's last sample."""
        return self.start_tick + self.num_samples - 1 if self.end_tick is None else self.end_tick

    def index(self, tick: int) -> int:
        """Row for a tick; before the start: the first row, after the end: the last."""
        return min(max(tick - self.start_tick, 0), self.num_samples - 1)

    def row(self, tick: int) -> int | None:
        """Row for a tick, None when it lies in a later window of the reference (``window_row``)."""
        return window_row(self.start_tick, self.num_samples, self.last_tick, tick)

    def joint(self, j: int) -> Sampled:
        """One joint's columns (n x 1 copies): what a servo keeps of a long reference."""
        return Sampled(
            self.start_tick,
            self.period_s,
            self.position[:, j : j + 1].copy(),
            self.velocity[:, j : j + 1].copy(),
            self.acceleration[:, j : j + 1].copy(),
            self.end_tick,
        )

    def window(self, start_tick: int, num_samples: int) -> Sampled:
        """Ticks start_tick .. + num_samples - 1 of this reference, as a window of it."""
        a = start_tick - self.start_tick
        b = a + num_samples
        return Sampled(
            start_tick, self.period_s, self.position[a:b], self.velocity[a:b], self.acceleration[a:b], self.last_tick
        )


class WindowSchedule:
    """When a reference's publisher sends which window (the trajectory node's rule).

    The reference spans ticks ``first_tick`` .. ``end_tick``. Window w holds ticks
    first + w * size .. first + (w + 1) * size + overlap - 1 (cut at the end): it is due
    once the plant's clock reaches its first tick (window 0 at once), so a consumer holding
    only the latest window (a latched topic of depth 1) has the present tick and, for
    ``overlap`` ticks more, the next window's start: time for the next window to arrive.
    """

    def __init__(self, first_tick: int, end_tick: int, size: int, overlap: int) -> None:
        self.first, self.end, self.size, self.overlap = first_tick, end_tick, size, overlap
        self.sent = -1  # the last window sent

    def due(self, tick: int) -> list[tuple[int, int]]:
        """(start tick, samples) of the windows due by ``tick`` and not yet sent: the
        latest only (a consumer needs no window the clock has passed)."""
        # the first window that reaches the end is the last
        last = max(0, -(-(self.end - self.first + 1 - self.overlap) // self.size) - 1)
        w = min(max(tick - self.first, 0) // self.size, last)
        if w <= self.sent:
            return []
        self.sent = w
        start = self.first + w * self.size
        return [(start, min(self.size + self.overlap, self.end - start + 1))]


@dataclass(frozen=True)
class Reference:
    base_rad: tuple[float, ...]
    segments: tuple[Segment, ...] = field(default_factory=tuple)

    def sample_times(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        q = np.tile(np.asarray(self.base_rad, dtype=float), (t.size, 1))
        qd = np.zeros_like(q)
        qdd = np.zeros_like(q)
        for seg in self.segments:
            a, b, c = seg.sample(t)
            q[:, seg.joint] += a
            qd[:, seg.joint] += b
            qdd[:, seg.joint] += c
        return q, qd, qdd

    def sample(self, num_ticks: int, period_s: float, start_tick: int = 0) -> Sampled:
        ticks = np.arange(start_tick, start_tick + num_ticks)
        q, qd, qdd = self.sample_times(ticks * period_s)
        return Sampled(start_tick, period_s, q, qd, qdd)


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


def joined(before: Sampled, after: Sampled) -> Sampled:
    """``before`` and then ``after`` (which begins at the tick after ``before``'s last)."""
    if after.start_tick != before.start_tick + before.num_samples:
        raise ValueError(f"cannot join samples ending at tick {before.last_tick} to samples from {after.start_tick}")
    return Sampled(
        before.start_tick,
        before.period_s,
        np.vstack([before.position, after.position]),
        np.vstack([before.velocity, after.velocity]),
        np.vstack([before.acceleration, after.acceleration]),
    )


@dataclass(frozen=True)
class SegmentSpec:
    """One reference segment as a scenario file writes it (angles in degrees)."""

    type: Literal["step", "sinusoid", "ramp", "point_to_point"]
    joint: str
    amplitude_deg: float = 0.0  # step size, sinusoid amplitude, p2p displacement
    frequency_hz: float = 0.0
    offset_deg: float = 0.0
    phase_deg: float = 0.0
    speed_deg_s: float = 0.0  # ramp
    start_s: float = 0.0
    stop_s: float | None = None  # ramp
    duration_s: float | None = None  # point_to_point; None: fastest within limits
    max_acceleration_deg_s2: float = 1000.0  # point_to_point sizing

    def segment(self, params: ArmParams) -> Segment:
        j = params.index(self.joint)
        r = math.radians
        if self.type == "step":
            return Step(j, r(self.amplitude_deg), self.start_s)
        if self.type == "sinusoid":
            return Sinusoid(
                j, r(self.amplitude_deg), self.frequency_hz, r(self.offset_deg), r(self.phase_deg), self.start_s
            )
        if self.type == "ramp":
            return Ramp(j, r(self.speed_deg_s), self.start_s, math.inf if self.stop_s is None else self.stop_s)
        if self.duration_s is not None:
            return PointToPoint(j, r(self.amplitude_deg), self.start_s, self.duration_s)
        return PointToPoint.fastest(
            j, r(self.amplitude_deg), self.start_s, float(params.speed_limit[j]), r(self.max_acceleration_deg_s2)
        )


@dataclass(frozen=True, kw_only=True)
class ReferenceSpec:
    """The part of a scenario file that defines its reference and its ticks.

    A scenario (ddarm_sim.runs.scenario.Scenario) extends it; the trajectory node reads
    only these keys of a scenario file (``load_reference_spec``), so the control package
    needs nothing of the simulator's.
    """

    duration_s: float
    initial_position_deg: tuple[float, float, float, float, float, float] = (0.0,) * 6
    control_rate_hz: float = 1000.0
    reference: tuple[SegmentSpec, ...] = ()

    @property
    def period_ns(self) -> int:
        return int(round(1e9 / self.control_rate_hz))

    @property
    def period_s(self) -> float:
        return self.period_ns * 1e-9

    @property
    def num_ticks(self) -> int:
        return int(round(self.duration_s * 1e9 / self.period_ns))

    @property
    def q0(self) -> np.ndarray:
        return np.radians(np.array(self.initial_position_deg, dtype=float))

    def reference_object(self, params: ArmParams) -> Reference:
        return Reference(tuple(self.q0.tolist()), tuple(s.segment(params) for s in self.reference))

    def sampled_reference(self, params: ArmParams) -> Sampled:
        """The reference at every tick of the run, 0 .. num_ticks."""
        return self.reference_object(params).sample(self.num_ticks + 1, self.period_s)

    def sampled_windows(self, params: ArmParams, size: int | None = None) -> Iterator[Sampled]:
        """The same samples as ``sampled_reference``, ``size`` (WINDOW_TICKS) ticks at a time."""
        reference, rows, size = self.reference_object(params), self.num_ticks + 1, size or WINDOW_TICKS
        for start in range(0, rows, size):
            window = reference.sample(min(size, rows - start), self.period_s, start)
            yield dataclasses.replace(window, end_tick=rows - 1)


def load_reference_spec(path: Path | str) -> ReferenceSpec:
    """The reference keys of a scenario file, strictly typed (the other keys are the
    runner's: ``ddarm launch`` checks the whole file before any node starts)."""
    data = read_yaml(path)
    if not isinstance(data, dict):
        return load_dataclass(ReferenceSpec, data, str(path), "scenario")
    keys = {f for f in ReferenceSpec.__dataclass_fields__}
    return load_dataclass(ReferenceSpec, {k: v for k, v in data.items() if k in keys}, str(path), "scenario")
