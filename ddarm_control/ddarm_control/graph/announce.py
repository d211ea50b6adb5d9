"""What the nodes say that the launcher and the other nodes act on: one definition for all.

The recorder and the plant say it on their latched status topics
(/ddarm/recorder/status, /ddarm/plant/status: reliable, transient local) and in their
logs, in the same words. The nodes wait for each other on the topics (the plant and the
state publisher for the recorder's "recording"); so does the launcher where it shares
the graph's network (``RunEvents`` fed by runs/status_watch.py). A run whose processes a
command prefix starts elsewhere (other network namespaces or hosts, where the launcher
has no view of DDS) feeds ``RunEvents`` from the lines of their logs instead, as ros2
launch's process-output event handlers do. What the launcher acts on: start the other
nodes once the recorder is ready, start the stall clock once the plant runs, show and
watch the simulated time's progress.
"""

from __future__ import annotations

import re
import signal
import threading
import time
from collections.abc import Callable

#: a graph process given this signal writes the Python stack of each of its threads to
#: stderr (its run log) and goes on: how ``ddarm launch`` shows where a stalled run's
#: processes are (blocked in a DDS write, waiting in a callback) before it stops them
STACK_DUMP_SIGNAL = signal.SIGUSR1

RECORDER_READY = "recorder ready"  # the recorder's subscriptions exist: start the others
RECORDER_CLOSED = "recorder closed"  # the bag is closed; the rest of the line: tick coverage
#: how the recorder's latched status on /ddarm/recorder/status begins once it has had a
#: message of every ``ready_topics`` topic: the plant and the state publisher wait for it
RECORDING = "recording"
GRAPH_READY = "graph ready"  # the plant runs from tick 0
HOLDING = "holding tick 0"  # the plant waits for the graph (what for follows)
CANNOT_START = "cannot start"  # the plant gave up waiting
FINISHED = "finished at tick"  # the plant's closing status
PROGRESS = "progress: t ="  # each progress_period_s of simulated time


def says_recording(status) -> bool:
    """Whether a diagnostic_msgs/DiagnosticArray from the recorder says ``RECORDING``."""
    return any(st.message.startswith(RECORDING) for st in status.status)


def finished_line(
    tick: int,
    time_s: float,
    resends: int,
    holds: int,
    stalls: int,
    extra: str,
    p50_ms: float,
    p99_ms: float,
    cpu_s: float,
) -> str:
    """The plant's closing status (read back by ``finished_values``)."""
    return (
        f"{FINISHED} {tick} ({time_s:g} s simulated), {resends} re-sends, {holds} holds for "
        f"the recorder, {stalls} plant stalls excused{extra}, tick wall p50 {p50_ms:.3f} ms "
        f"p99 {p99_ms:.3f} ms, cpu {cpu_s:.2f} s"
    )


_FINISHED_VALUES = re.compile(
    r"(?P<tick>\d+) \((?P<time_s>[\d.e+-]+) s simulated\), (?P<resends>\d+) re-sends, (?P<holds>\d+) holds "
    r"for the recorder, (?P<stalls>\d+) plant stalls excused.*tick wall p50 (?P<p50_ms>[\d.]+|nan) ms "
    r"p99 (?P<p99_ms>[\d.]+|nan) ms, cpu (?P<cpu_s>[\d.]+) s"
)


def finished_values(line: str) -> dict[str, float] | None:
    """The numbers of the plant's closing status line, None for another line."""
    m = _FINISHED_VALUES.search(line) if FINISHED in line else None
    return {k: float(v) for k, v in m.groupdict().items()} if m else None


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


def missing_tail(coverage: str, finished: str) -> str:
    """What the bag lacks at its end, in words ("" when nothing): the recorder's coverage
    ("every tick 0..N ...") ends before the plant's closing status's last tick."""
    done = finished_values(finished) if finished else None
    m = re.match(r"every tick \d+\.\.(\d+) ", coverage)
    if done is None or m is None or int(m.group(1)) >= int(done["tick"]):
        return ""
    last, end = int(m.group(1)), int(done["tick"])
    return f"but the plant finished at tick {end}: ticks {last + 1}..{end} are not in the bag"


def progress_line(time_s: float) -> str:
    return f"{PROGRESS} {time_s:.3f} s simulated"


def progress_of(line: str) -> str | None:
    """The simulated time (text, s) of a progress line, None for another line."""
    if PROGRESS not in line:
        return None
    return line.split(PROGRESS, 1)[1].split("s", 1)[0].strip()


def last_line(log: str, marker: str) -> str:
    """The message (after the logger's "[...]: " prefix) of the last line of ``log`` that
    contains ``marker``; empty when none does."""
    lines = [line for line in log.splitlines() if marker in line]
    return lines[-1].split("]: ", 1)[-1] if lines else ""


class RunEvents:
    """What the launcher knows of a run from the recorder's and the plant's words (status
    messages, or log lines: ``hear``): the recorder is ready, the plant runs from tick 0,
    the wall time of the latest progress of its simulated time."""

    #: the nodes whose words it takes
    SOURCES = ("recorder", "plant")

    def __init__(self, on_progress: Callable[[str], None] = lambda t: None) -> None:
        """``on_progress``: called with the simulated time (text, s) of each progress report."""
        self.recorder_ready = threading.Event()
        self.graph_ready = threading.Event()
        self.progress_at = time.monotonic()
        self.on_progress = on_progress

    def hear(self, source: str, message: str) -> None:
        """One status message, or log line, of ``source`` ("recorder" or "plant")."""
        message = message.split("]: ", 1)[-1]  # a log line: its message
        if source == "recorder" and message.startswith((RECORDER_READY, RECORDING)):
            self.recorder_ready.set()
        elif source == "plant":
            t = progress_of(message)
            if t is not None or message.startswith((GRAPH_READY, FINISHED)):
                if not self.graph_ready.is_set() or t is not None:
                    self.progress_at = time.monotonic()
                self.graph_ready.set()
            if t is not None:
                self.on_progress(t)
