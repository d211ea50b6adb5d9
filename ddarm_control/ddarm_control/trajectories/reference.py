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
