"""How the plant node advances time, ROS-free: what both drivers share (start-up, the
step, the actions they return). lockstep.py and realtime.py hold the two modes.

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
than ``command_max_age_s`` (or none) is a fault for that tick (u = 0). The plant node takes
the commands DDS holds at the period (no wake-up per command: a command matters only when
the plant steps), each as arrived when DDS received it; a command from a node in its own
process arrives when it is handed over.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np

from ddarm_sim.plant.disturbance import Disturbance
from ddarm_sim.plant.plant import Measurement, Plant

#: how the plant advances: lockstep (when every command of the tick arrived) or realtime
PlantMode = Literal["lockstep", "realtime"]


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


class Driver:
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

    @property
    def recorder_has_all(self) -> bool:
        """Whether the recorder has every tick published: no flow control here."""
        return True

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
        graph = ready()
        if graph.subscribers < self.min_subscribers:
            return []
        actions: list[Action] = []
        if self.sent_at is None or now - self.sent_at > self.timing.resend_s:
            actions.append(Publish(self.plant.measure()))  # tick 0, until the recorder has it
            self.sent_at = now
        if graph.recorder_ready:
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


def resend_gap(timing: Timing, resent: int) -> float:
    """How long the plant waits before re-sending a tick already re-sent ``resent`` times:
    ``resend_s`` doubled each time, at most a quarter of ``fault_s`` (so a joint is faulted
    only after several re-sends), never less than ``resend_s``."""
    return max(timing.resend_s, min(timing.resend_s * 2.0 ** min(resent, 30), timing.fault_s / 4.0))
