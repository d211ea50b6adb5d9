"""What the nodes say that the launcher and the other nodes act on: one definition for all.

The recorder and the plant say it on their latched status topics
(/ddarm/recorder/status, /ddarm/plant/status: reliable, transient local) as typed
key/values of a diagnostic_msgs/DiagnosticStatus (``EVENT`` names what a status says; a
closing status carries its figures: ``PlantSummary``, ``Coverage``), with a message in
words for people, which their logs print too. The nodes wait for each other on the
topics (the plant and the state publisher for the recorder's "recording"); so does the
launcher where it shares the graph's network (``RunEvents`` fed by runs/status_watch.py).
A run whose processes a command prefix starts elsewhere (other network namespaces or
hosts, where the launcher has no view of DDS) feeds ``RunEvents`` from the lines of their
logs instead, as ros2 launch's process-output event handlers do (``parse_line``: the
same events and figures from the words). What the launcher acts on: start the other
nodes once the recorder is ready, start the stall clock once the plant runs, show and
watch the simulated time's progress, and the run's summary and the bag's coverage at
its end.
"""

from __future__ import annotations

import dataclasses
import re
import signal
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass

#: a graph process given this signal writes the Python stack of each of its threads to
#: stderr (its run log) and goes on: how ``ddarm launch`` shows where a stalled run's
#: processes are (blocked in a DDS write, waiting in a callback) before it stops them
STACK_DUMP_SIGNAL = signal.SIGUSR1

#: the key of a status's values that names what it says: one of the events below
EVENT = "event"
#: the key naming the latest event a node announced as its state
#: (``StatusReporter.announce_state``): every later status of the node carries it, so a
#: subscriber that keeps only the latest status (depth 1) knows it, whatever came after it
STATE = "state"

# the events, and the words each status message begins with (its log line too)
RECORDER_READY = "recorder ready"  # the recorder's subscriptions exist: start the others
RECORDING = "recording"  # the recorder has had a message of every ``ready_topics`` topic
RECORDER_CLOSED = "recorder closed"  # the bag is closed: ``Coverage``
GRAPH_READY = "graph ready"  # the plant runs from tick 0
HOLDING = "holding tick 0"  # the plant waits for the graph (what for follows)
CANNOT_START = "cannot start"  # the plant gave up waiting
FINISHED = "finished at tick"  # the plant's closing status: ``PlantSummary``
PROGRESS = "progress: t ="  # each progress_period_s of simulated time (value ``time_s``)

#: each event's name in a status's ``EVENT`` value
EVENT_NAMES = {
    RECORDER_READY: "recorder_ready",
    RECORDING: "recording",
    RECORDER_CLOSED: "recorder_closed",
    GRAPH_READY: "graph_ready",
    HOLDING: "holding",
    CANNOT_START: "cannot_start",
    FINISHED: "finished",
    PROGRESS: "progress",
}


def words_of(message: str) -> str | None:
    """The event words a status message begins with; None for a message that says none."""
    return next((w for w in EVENT_NAMES if message.startswith(w)), None)


def event_values(message: str, **values: object) -> dict[str, str]:
    """The typed values of a status whose message says an event (begins with its words)."""
    words = words_of(message)
    if words is None:
        raise ValueError(f"a status that says no event: {message!r}")
    return {EVENT: EVENT_NAMES[words], **{k: _text(v) for k, v in values.items()}}


def _text(value: object) -> str:
    return ("true" if value else "false") if isinstance(value, bool) else str(value)


def says_recording(status) -> bool:
    """Whether a diagnostic_msgs/DiagnosticArray from the recorder says ``RECORDING``: as
    its event, or as the state every later status carries (``STATE``), so a subscriber
    that keeps only the latest status reads it behind the refusals that followed it."""
    name = EVENT_NAMES[RECORDING]
    return any(kv.key in (EVENT, STATE) and kv.value == name for st in status.status for kv in st.values)


@dataclass(frozen=True)
class _Figures:
    """A closing status's figures: its values as text, and back (``from_values``)."""

    def values(self) -> dict[str, str]:
        return {f.name: _text(v) for f in dataclasses.fields(self) if (v := getattr(self, f.name)) is not None}

    @classmethod
    def from_values(cls, values: Mapping[str, str]):
        """The figures of a status's values; None when one it needs is missing or bad."""
        kwargs: dict[str, object] = {}
        try:
            for f in dataclasses.fields(cls):
                raw = values.get(f.name)
                kind = str(f.type).split(" |")[0]
                if raw is None:
                    if "None" not in str(f.type):
                        return None
                    kwargs[f.name] = None
                else:
                    kwargs[f.name] = raw if kind == "str" else raw == "true" if kind == "bool" else _number(kind, raw)
        except ValueError:
            return None
        return cls(**kwargs)


def _number(kind: str, raw: str) -> float | int:
    return int(raw) if kind == "int" else float(raw)


@dataclass(frozen=True)
class PlantSummary(_Figures):
    """The plant's closing status: its last tick, the lockstep's re-sends, holds for the
    recorder and excused stalls, the wall time between ticks, its CPU; on the wall clock
    (realtime) also how fresh the commands were (joint-ticks) and their age."""

    tick: int
    time_s: float
    resends: int
    holds: int
    stalls: int
    p50_ms: float
    p99_ms: float
    cpu_s: float
    faulted_ticks: int | None = None
    fresh: int | None = None
    stale: int | None = None
    missing: int | None = None
    age_p50_ms: float | None = None
    age_p99_ms: float | None = None

    @property
    def realtime(self) -> bool:
        return self.fresh is not None

    def text(self) -> str:
        """In words (the status's message and the plant's log line; ``parse_line`` reads it)."""
        extra = (
            f", {self.faulted_ticks} ticks with a missing command; realtime commands fresh {self.fresh}, "
            f"stale {self.stale}, missing {self.missing} (joint-ticks); "
            f"command age p50 {self.age_p50_ms:.3f} ms, p99 {self.age_p99_ms:.3f} ms"
            if self.realtime
            else ""
        )
        return (
            f"{FINISHED} {self.tick} ({self.time_s:g} s simulated), {self.resends} re-sends, {self.holds} holds "
            f"for the recorder, {self.stalls} plant stalls excused{extra}, tick wall p50 {self.p50_ms:.3f} ms "
            f"p99 {self.p99_ms:.3f} ms, cpu {self.cpu_s:.2f} s"
        )


@dataclass(frozen=True)
class Coverage(_Figures):
    """The recorder's closing status: the bag's messages, and whether it holds every tick
    ``first_tick``..``last_tick`` of the per-tick topics (``text`` says which are missing
    otherwise); no ticks when it recorded no per-tick topic."""

    bag: str
    messages: int
    complete: bool
    text: str
    first_tick: int | None = None
    last_tick: int | None = None

    def line(self) -> str:
        """In words (the status's message and the recorder's log line)."""
        return f"{RECORDER_CLOSED} {self.bag}: {self.messages} messages; {self.text}"

    def ending_before(self, summary: PlantSummary | None) -> Coverage:
        """Itself, or not complete when it ends before the plant's last tick (the recorder
        knows only the ticks it saw: the plant knows the last one)."""
        if summary is None or self.last_tick is None or self.last_tick >= summary.tick:
            return self
        tail = f"but the plant finished at tick {summary.tick}: ticks {self.last_tick + 1}..{summary.tick} are not in the bag"
        return dataclasses.replace(self, complete=False, text=f"{self.text}; {tail}")


_FLOAT = r"[\d.e+-]+|nan"
_FINISHED_WORDS = re.compile(
    rf"{FINISHED} (?P<tick>\d+) \((?P<time_s>{_FLOAT}) s simulated\), (?P<resends>\d+) re-sends, (?P<holds>\d+) "
    r"holds for the recorder, (?P<stalls>\d+) plant stalls excused"
    r"(, (?P<faulted_ticks>\d+) ticks with a missing command; realtime commands fresh (?P<fresh>\d+), stale "
    rf"(?P<stale>\d+), missing (?P<missing>\d+) \(joint-ticks\); command age p50 (?P<age_p50_ms>{_FLOAT}) ms, p99 "
    rf"(?P<age_p99_ms>{_FLOAT}) ms)?, tick wall p50 (?P<p50_ms>{_FLOAT}) ms p99 (?P<p99_ms>{_FLOAT}) ms, "
    r"cpu (?P<cpu_s>[\d.]+) s"
)
_CLOSED_WORDS = re.compile(rf"{RECORDER_CLOSED} (?P<bag>.*): (?P<messages>\d+) messages; (?P<text>.*)")
_TICKS_WORDS = re.compile(r"(?:every tick |\(ticks )(?P<first_tick>\d+)\.\.(?P<last_tick>\d+)")


def parse_line(message: str) -> dict[str, str] | None:
    """The event and values of a status message in words (a log line's message, for a run
    whose statuses the launcher cannot hear); None for a message that says no event."""
    words = words_of(message)
    if words is None:
        return None
    values: dict[str, str] = {EVENT: EVENT_NAMES[words]}
    if words == PROGRESS:
        values["time_s"] = message[len(PROGRESS) :].split("s", 1)[0].strip()
    elif words == FINISHED:
        m = _FINISHED_WORDS.match(message)
        values.update({k: v for k, v in (m.groupdict() if m else {}).items() if v is not None})
    elif words == RECORDER_CLOSED:
        m = _CLOSED_WORDS.match(message)
        if m:
            values.update(m.groupdict(), complete=_text(m["text"].startswith("every tick")))
            ticks = _TICKS_WORDS.search(m["text"])
            values.update(ticks.groupdict() if ticks else {})
    return values


def holding_reason(
    silent: list[str],
    external: tuple[str, ...],
    subscribers: int,
    min_subscribers: int,
    recorder_ready: bool,
    command_topic: Callable[[str], str],
) -> str:
    """What the plant holds tick 0 for, in words: the joints with no command yet (an
    external one with what its controller must do), the subscribers of /joint_states
    still missing, the recorder."""
    parts = []
    if silent:
        parts.append(
            "no command yet from "
            + ", ".join(
                name
                + (
                    " (external: its controller must subscribe to /joint_states "
                    f"and publish ddarm_msgs/JointCommand on {command_topic(name)})"
                    if name in external
                    else ""
                )
                for name in silent
            )
        )
    if subscribers < min_subscribers:
        parts.append(f"{subscribers} of {min_subscribers} subscribers of /joint_states")
    if not recorder_ready:
        parts.append("the recorder has not yet received every per-tick topic")
    return "; ".join(parts) or "nothing"


def progress_line(time_s: float) -> str:
    return f"{PROGRESS} {time_s:.3f} s simulated"


def last_line(log: str, marker: str) -> str:
    """The message (after the logger's "[...]: " prefix) of the last line of ``log`` that
    contains ``marker``; empty when none does."""
    lines = [line for line in log.splitlines() if marker in line]
    return lines[-1].split("]: ", 1)[-1] if lines else ""


class RunEvents:
    """What the launcher knows of a run from the recorder's and the plant's statuses
    (``hear``: a status's message and values, or a log line): the recorder is ready, the
    plant runs from tick 0, the wall time of the latest progress of its simulated time,
    the plant's ``summary`` and the recorder's ``coverage`` once they are said."""

    #: the nodes whose words it takes, and the events each says
    SOURCES = ("recorder", "plant")
    _SAYS = {
        "recorder": {"recorder_ready", "recording", "recorder_closed"},
        "plant": {"graph_ready", "holding", "cannot_start", "progress", "finished"},
    }

    def __init__(self, on_progress: Callable[[str], None] = lambda t: None) -> None:
        """``on_progress``: called with the simulated time (text, s) of each progress report."""
        self.recorder_ready = threading.Event()
        self.graph_ready = threading.Event()
        self.progress_at = time.monotonic()
        self.on_progress = on_progress
        self.summary: PlantSummary | None = None
        self.coverage: Coverage | None = None
        self.ended = threading.Condition()

    def hear(self, source: str, message: str, values: Mapping[str, str] | None = None) -> None:
        """One status of ``source`` ("recorder" or "plant"): its message and values, or
        (``values`` None) a line of its log, read for the same event."""
        if values is None:
            values = parse_line(message.split("]: ", 1)[-1])  # a log line: its message
            if values is None:
                return
        name = values.get(EVENT, "")
        if name not in self._SAYS.get(source, ()):
            return
        if name in ("recorder_ready", "recording"):
            self.recorder_ready.set()
        elif name in ("graph_ready", "progress", "finished"):
            if not self.graph_ready.is_set() or name == "progress":
                self.progress_at = time.monotonic()
            self.graph_ready.set()
            if name == "progress":
                self.on_progress(values.get("time_s", "?"))
        with self.ended:
            if name == "finished":
                self.summary = PlantSummary.from_values(values) or self.summary
            elif name == "recorder_closed":
                self.coverage = Coverage.from_values(values) or self.coverage
            self.ended.notify_all()

    def hear_last_words(self, source: str, log: str) -> None:
        """The closing status of ``source`` from the lines of its log, if its status was not heard."""
        if source == "plant" and self.summary is None:
            self.hear(source, last_line(log, FINISHED))
        elif source == "recorder" and self.coverage is None:
            self.hear(source, last_line(log, RECORDER_CLOSED))

    def wait_for_end(self, summary: bool, coverage: bool, timeout_s: float) -> None:
        """Until the summary and the coverage asked for have been heard, at most ``timeout_s``."""
        with self.ended:
            self.ended.wait_for(
                lambda: (self.summary is not None or not summary) and (self.coverage is not None or not coverage),
                timeout_s,
            )
