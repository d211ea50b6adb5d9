"""Realtime: the driver that steps every control period of the wall clock with each
joint's latest command, and how fresh those commands were (driver.py's docstring holds
the rules of both modes)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ddarm_sim.plant.plant import Plant
from ddarm_sim.stepping.driver import Action, Driver, Readiness, Timing


def histogram_bin(seconds: float) -> int:
    """The bin of a wall-clock duration in a 10 us histogram to 100 ms (constant memory)."""
    return min(max(int(seconds * 1e5), 0), 10_000)


def histogram_percentile_ms(counts: np.ndarray, q: float) -> float:
    """Percentile q (ms) of a 10 us histogram (bin centres); NaN when empty."""
    total = counts.sum()
    if total == 0:
        return float("nan")
    k = int(np.searchsorted(np.cumsum(counts), q / 100.0 * total))
    return (k + 0.5) * 0.01


@dataclass
class Freshness:
    """Realtime mode: what each joint's command was when the plant stepped with it, over
    the run (joint-ticks): fresh (arrived since the previous step), stale (an older one,
    still within ``command_max_age_s``), missing (none, or too old: u = 0); and the age
    of each command used, as a histogram of 10 us bins to 100 ms (constant memory)."""

    fresh: int = 0
    stale: int = 0
    missing: int = 0
    age_counts: np.ndarray = field(default_factory=lambda: np.zeros(10_001, dtype=np.int64))

    def add_age(self, age_s: float) -> None:
        self.age_counts[histogram_bin(age_s)] += 1

    def age_percentile_ms(self, q: float) -> float:
        return histogram_percentile_ms(self.age_counts, q)

    def figures(self) -> dict[str, int | float]:
        """The counts, and the commands' age p50 and p99 (ms): the plant's closing status has them."""
        return {
            "fresh": self.fresh,
            "stale": self.stale,
            "missing": self.missing,
            "age_p50_ms": self.age_percentile_ms(50),
            "age_p99_ms": self.age_percentile_ms(99),
        }


class RealtimeDriver(Driver):
    def __init__(self, plant: Plant, timing: Timing, **kw) -> None:
        super().__init__(plant, timing, **kw)
        self.latest: dict[int, tuple[float, float]] = {}  # joint -> (u, wall time)
        self.started = False
        self.faulted_ticks = 0
        self.freshness = Freshness()
        self.stepped_at: float | None = None  # wall time of the previous step

    def on_command(self, now: float, joint: int, voltage: float) -> bool:
        """A servo's latest command; False when refused (not finite)."""
        self.hear(joint)
        if not math.isfinite(voltage):
            return False
        if not self.finished and self.graph_ready:
            self.latest[joint] = (voltage, now)
        return True

    def on_period(self, now: float, ready: Callable[[], Readiness]) -> list[Action]:
        if self.finished:
            return []
        if not self.graph_ready:
            return self._startup(now, ready)
        # six numbers: Python lists, one array each at the end (numpy's calls on six
        # elements took 4.2 us a period, the lists 1.4 us: timeit)
        u, faulted, max_age = [0.0] * 6, [True] * 6, self.timing.command_max_age_s
        for i, (volts, at) in self.latest.items():
            if now - at <= max_age:
                u[i], faulted[i] = volts, False
        any_faulted = True in faulted
        if any_faulted and self.started:
            self.faulted_ticks += 1
        self.started = self.started or not any_faulted
        if self.started:
            f = self.freshness
            f.missing += faulted.count(True)
            for i, (_, at) in self.latest.items():
                if not faulted[i]:
                    f.add_age(now - at)
                    if self.stepped_at is None or at > self.stepped_at:
                        f.fresh += 1
                    else:
                        f.stale += 1
        self.stepped_at = now
        return self._step(now, np.array(u), np.array(faulted))
