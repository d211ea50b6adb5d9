"""How the plant node advances time, ROS-free: the lockstep barrier and the two drivers.

The node is a thin adapter: it hands a driver the wall-clock time ``now`` and what
arrived (commands, timer wake-ups, how many subscribers it has, whether the recorder is
ready) and carries out the actions the driver returns (publish a tick, re-send the
state, report a fault, finish). The drivers own every rule:

Start-up (both modes): tick 0 is published (all topics) and re-sent every
``resend_s`` until the graph is ready (enough subscribers of /joint_states and, when
asked, the recorder receiving every per-tick topic); nothing counts before that. A graph
not ready within ``startup_s`` fails the run, and so does a joint that has sent no command
at all by then (``StartupFailed.silent`` names them: e.g. an external controller that
never came).

Lockstep: at tick k the plant has published the state for t_k; it advances to t_k+1 when
every joint that is not faulted has a valid command stamped k (``LockstepBarrier``).
Commands for other ticks are ignored and counted. The state is re-sent after
``resend_s`` without progress, and again after twice the last gap (``resend_gap``, up to
a quarter of ``fault_s``): a lost message is re-sent at once, while a graph that waits
for something else (a servo waiting for its next reference window answers as soon as the
window comes) is not flooded with re-sent states and repeated answers, which would
overflow the recorder's transport queue. A joint whose command is missing for ``fault_s`` is
faulted and gets the safe input u = 0 until a valid command for the current tick comes
again. The barrier moves only once the step has been computed: a step that raises leaves
the barrier on its tick (the node then stops the run).

Flow control with the recorder (lockstep, ``recorder_window`` ticks): the recorder reports
the latest tick it has written; the plant does not publish a tick more than the window
ahead of it. A recorder that falls behind (its queues hold 1000 messages a topic; on two
busy cores a low-priority recorder can lag by more) then holds the plant instead of losing
ticks: a held tick is neither re-sent nor faulted. A recorder silent for ``recorder_s``
while it holds the plant is given up (``RecorderLost``): the run goes on without the hold.

The plant's own stalls are nobody's silence: when the node finds that it did not run for
a while (its watchdog wakes far later than its period: the process descheduled, or
blocked in a DDS write), it ``excuse``s that time before any decision, so the commands
that waited in its queue meanwhile are taken before a fault could be declared.

Realtime: every period the plant steps with each joint's latest command; a command older
than ``command_max_age_s`` (or none) is a fault for that tick (u = 0).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum
from typing import Literal, NamedTuple

import numpy as np

from ddarm_sim.plant.disturbance import Disturbance
from ddarm_sim.plant.plant import Measurement, Plant

#: how the plant advances: lockstep (when every command of the tick arrived) or realtime
PlantMode = Literal["lockstep", "realtime"]


class Offer(Enum):
    ACCEPTED = "accepted"
    DUPLICATE = "duplicate"  # a second command for the same tick: first one kept
    STALE = "stale"  # stamped for an earlier tick (e.g. answer to a resend)
    FUTURE = "future"  # stamped for a tick not yet published: refused
    NOT_FINITE = "not_finite"
    WRONG_JOINT = "wrong_joint"


@dataclass
class LockstepBarrier:
    n_joints: int = 6
    tick: int = 0
    voltages: np.ndarray = field(default_factory=lambda: np.zeros(6))
    have: np.ndarray = field(default_factory=lambda: np.zeros(6, bool))
    faulted: np.ndarray = field(default_factory=lambda: np.zeros(6, bool))

    def offer(self, joint_index: int, tick: int, voltage: float) -> Offer:
        """Take one servo command; returns what happened to it."""
        outcome = self._classify(joint_index, tick, voltage)
        if outcome is Offer.ACCEPTED:
            self.voltages[joint_index] = voltage
            self.have[joint_index] = True
            self.faulted[joint_index] = False
        return outcome

    def _classify(self, joint_index: int, tick: int, voltage: float) -> Offer:
        if not 0 <= joint_index < self.n_joints:
            return Offer.WRONG_JOINT
        if not math.isfinite(voltage):
            return Offer.NOT_FINITE
        if tick < self.tick:
            return Offer.STALE
        if tick > self.tick:
            return Offer.FUTURE
        if self.have[joint_index]:
            return Offer.DUPLICATE
        return Offer.ACCEPTED

    @property
    def missing(self) -> np.ndarray:
        """Joints still awaited (faulted joints do not hold the tick back)."""
        return ~self.have & ~self.faulted

    def ready(self) -> bool:
        return not self.missing.any()

    def declare_fault(self) -> np.ndarray:
        """Mark the joints still missing as faulted; returns the newly faulted mask."""
        new = self.missing.copy()
        self.faulted |= new
        return new

    def pending(self) -> tuple[np.ndarray, np.ndarray]:
        """(u, faulted) to apply for this tick; the barrier stays on it until ``commit``."""
        if not self.ready():
            raise RuntimeError(f"tick {self.tick}: joints {np.flatnonzero(self.missing)} missing")
        return np.where(self.faulted, 0.0, self.voltages), self.faulted.copy()

    def commit(self) -> None:
        """The tick has been stepped: wait for the next one's commands."""
        self.tick += 1
        self.have[:] = False


@dataclass
class Timing:
    """The drivers' wall-clock limits (s). Mutable: a parameter update takes effect at
    the next decision."""

    resend_s: float = 0.01
    fault_s: float = 1.0
    startup_s: float = 60.0
    command_max_age_s: float = 0.01
    recorder_s: float = 10.0


# -- actions ---------------------------------------------------------------------------
class Publish(NamedTuple):
    """Publish every per-tick topic for this measurement (a new tick, or tick 0 at start)."""

    measurement: Measurement


class Resend(NamedTuple):
    """Re-send the last /joint_states (best effort may have dropped it)."""


class Fault(NamedTuple):
    """Joints faulted for this tick: u = 0 (back-EMF braking only)."""

    joints: tuple[int, ...]
    tick: int
    after_s: float


class GraphReady(NamedTuple):
    """The graph is complete: the run starts from tick 0."""


class Finished(NamedTuple):
    tick: int


class StartupFailed(NamedTuple):
    waited_s: float
    silent: tuple[int, ...] = ()  # joints that sent no command at all


class RecorderLost(NamedTuple):
    """The recorder reported nothing for ``waited_s`` while the plant waited for it."""

    tick: int
    recorded: int
    waited_s: float


Action = Publish | Resend | Fault | GraphReady | Finished | StartupFailed | RecorderLost


@dataclass(frozen=True)
class Readiness:
    """What the node knows of the graph at a wake-up."""

    subscribers: int  # subscriptions of /joint_states
    recorder_ready: bool


class _Driver:
    """Start-up and the step shared by both modes."""

    def __init__(
        self,
        plant: Plant,
        timing: Timing,
        *,
        n_ticks: int | None = None,
        min_subscribers: int = 0,
        disturbance: tuple[int, Disturbance] | None = None,
        created_at: float = 0.0,
    ) -> None:
        self.plant = plant
        self.timing = timing
        self.n_ticks = n_ticks
        self.min_subscribers = min_subscribers
        self.disturbance = disturbance
        self.created_at = created_at
        self.graph_ready = False
        self.finished = False
        self.sent_at: float | None = None  # last time the state was (re-)sent
        self.published_at = created_at  # last time a new tick was published
        self.heard = np.zeros(6, bool)  # joints that have sent any command

    @property
    def last_tick_answered(self) -> bool:
        """Whether every servo has answered the last tick: never known without a barrier
        (realtime; the plant then stops after its grace time)."""
        return False

    def hear(self, joint: int) -> None:
        """A command came from ``joint`` (taken or not): it is there."""
        if 0 <= joint < 6:
            self.heard[joint] = True

    @property
    def silent(self) -> tuple[int, ...]:
        return tuple(int(i) for i in np.flatnonzero(~self.heard))

    def _startup(self, now: float, ready: Callable[[], Readiness]) -> list[Action]:
        waited = now - self.created_at
        if waited > self.timing.startup_s:
            self.finished = True
            return [StartupFailed(waited, self.silent)]
        ready = ready()
        if ready.subscribers < self.min_subscribers:
            return []
        actions: list[Action] = []
        if self.sent_at is None or now - self.sent_at > self.timing.resend_s:
            actions.append(Publish(self.plant.measure()))  # tick 0, until the recorder has it
            self.sent_at = now
        if ready.recorder_ready:
            self.graph_ready = True
            self.published_at = self.sent_at = now
            actions.append(GraphReady())
        return actions

    def _step(self, now: float, u: np.ndarray, faulted: np.ndarray) -> list[Action]:
        d = self.disturbance
        if d is not None and self.plant.state.tick == d[0]:
            self.plant.set_disturbance(d[1])
        m = self.plant.step(u, faulted=faulted)
        self.published_at = self.sent_at = now
        actions: list[Action] = [Publish(m)]
        if self.n_ticks is not None and m.tick >= self.n_ticks:
            self.finished = True
            actions.append(Finished(m.tick))
        return actions


class LockstepDriver(_Driver):
    def __init__(self, plant: Plant, timing: Timing, *, recorder_window: int | None = None, **kw) -> None:
        super().__init__(plant, timing, **kw)
        self.barrier = LockstepBarrier(tick=plant.state.tick)
        self.started = False  # a tick has been stepped
        self.resends = 0
        self.tick_resends = 0  # re-sends of the current tick (their gaps double)
        if recorder_window is not None and recorder_window < 1:
            raise ValueError(f"recorder_window must be >= 1 tick (or None: no flow control), got {recorder_window}")
        self.recorder_window = recorder_window
        self.recorded = plant.state.tick  # the latest tick the recorder has written
        self.recorded_at = self.created_at
        self.holds = 0  # times a complete tick waited for the recorder
        self.stalls = 0  # times the plant found it had not run (excuse)

    def on_command(self, now: float, joint: int, tick: int, voltage: float) -> tuple[Offer | None, list[Action]]:
        """A servo's command. None: not taken (the run is not running)."""
        self.hear(joint)
        if not self.graph_ready:
            return None, []
        outcome = self.barrier.offer(joint, tick, voltage)
        if self.finished:  # the last tick's answers: taken, never stepped
            return outcome, []
        return outcome, (self._advance_unless_held(now) if self.barrier.ready() else [])

    @property
    def last_tick_answered(self) -> bool:
        """The run has finished and every joint not faulted has answered its last tick: the
        run's last command is out (the recorder has it, or takes it before it closes)."""
        return self.finished and self.graph_ready and self.barrier.ready()

    def excuse(self, seconds: float) -> None:
        """The plant did not run for ``seconds``: that time counts toward no timeout."""
        self.stalls += 1
        self.published_at += seconds
        if self.sent_at is not None:
            self.sent_at += seconds
        self.recorded_at += seconds

    def on_recorded(self, now: float, tick: int) -> list[Action]:
        """The recorder has written every /joint_states up to ``tick``."""
        if tick > self.recorded:
            self.recorded, self.recorded_at = tick, now
        if self.finished or not self.graph_ready or not self.barrier.ready() or self.held:
            return []
        return self._advance(now)

    @property
    def held(self) -> bool:
        """The next tick would be more than the window ahead of the recorder."""
        return self.recorder_window is not None and self.barrier.tick + 1 - self.recorded > self.recorder_window

    def _advance_unless_held(self, now: float) -> list[Action]:
        if self.held:
            self.holds += 1  # the tick is complete; on_recorded advances it
            return []
        return self._advance(now)

    def on_timer(self, now: float, ready: Callable[[], Readiness]) -> list[Action]:
        """``ready`` is asked only while the graph starts up."""
        if self.finished:
            return []
        if not self.graph_ready:
            actions = self._startup(now, ready)
            if self.graph_ready:
                self.recorded_at = now
            return actions
        if self.barrier.ready() and self.held:  # complete, waiting for the recorder
            waited = now - max(self.recorded_at, self.published_at)
            if waited <= self.timing.recorder_s:
                return []
            self.recorder_window = None
            return [RecorderLost(self.barrier.tick, self.recorded, waited), *self._advance(now)]
        fault_after = self.timing.fault_s if self.started else self.timing.startup_s
        if now - self.published_at > fault_after and not self.started and (~self.heard).any():
            self.finished = True
            return [StartupFailed(now - self.created_at, self.silent)]
        if now - self.published_at > fault_after:
            new = self.barrier.declare_fault()
            actions: list[Action] = [Fault(tuple(int(i) for i in np.flatnonzero(new)), self.barrier.tick, fault_after)]
            self.published_at = now
            if self.barrier.ready():
                actions += self._advance_unless_held(now)
            return actions
        if now - (self.sent_at or 0.0) > resend_gap(self.timing, self.tick_resends):
            self.resends += 1
            self.tick_resends += 1
            self.sent_at = now
            return [Resend()]
        return []

    def _advance(self, now: float) -> list[Action]:
        u, faulted = self.barrier.pending()
        actions = self._step(now, u, faulted)  # raises: the barrier stays on its tick
        self.barrier.commit()
        self.tick_resends = 0
        self.started = True
        return actions


def resend_gap(timing: Timing, resent: int) -> float:
    """How long the plant waits before re-sending a tick already re-sent ``resent`` times:
    ``resend_s`` doubled each time, at most a quarter of ``fault_s`` (so a joint is faulted
    only after several re-sends), never less than ``resend_s``."""
    return max(timing.resend_s, min(timing.resend_s * 2.0 ** min(resent, 30), timing.fault_s / 4.0))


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

    def summary(self) -> str:
        return (
            f"commands fresh {self.fresh}, stale {self.stale}, missing {self.missing} (joint-ticks); "
            f"command age p50 {self.age_percentile_ms(50):.3f} ms, p99 {self.age_percentile_ms(99):.3f} ms"
        )


class RealtimeDriver(_Driver):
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
        u = np.zeros(6)
        faulted = np.ones(6, bool)
        for i, (volts, at) in self.latest.items():
            if now - at <= self.timing.command_max_age_s:
                u[i], faulted[i] = volts, False
        if faulted.any() and self.started:
            self.faulted_ticks += 1
        self.started = self.started or not faulted.any()
        if self.started:
            f = self.freshness
            f.missing += int(faulted.sum())
            for i, (_, at) in self.latest.items():
                if not faulted[i]:
                    f.add_age(now - at)
                    if self.stepped_at is None or at > self.stepped_at:
                        f.fresh += 1
                    else:
                        f.stale += 1
        self.stepped_at = now
        return self._step(now, u, faulted)
