"""What the launcher makes of the recorder's and the plant's statuses, heard as typed
status values or read from the lines of their logs (rcutils' default console format)."""

from __future__ import annotations

import time
from dataclasses import replace

import pytest

from ddarm_control.graph.announce import (
    EVENT,
    Coverage,
    PlantSummary,
    RunEvents,
    event_values,
    parse_line,
    progress_line,
)

LINE = "[INFO] [1765970000.123456789] [{node}]: {message}"

SUMMARY = PlantSummary(tick=600, time_s=0.6, resends=3, holds=1, stalls=0, p50_ms=0.1, p99_ms=0.3, cpu_s=1.0)
REALTIME = PlantSummary(
    tick=60000,
    time_s=60.0,
    resends=0,
    holds=0,
    stalls=2,
    p50_ms=1.005,
    p99_ms=2.375,
    cpu_s=41.5,
    faulted_ticks=4,
    fresh=59994,
    stale=5,
    missing=1,
    age_p50_ms=0.495,
    age_p99_ms=1.095,
)
COVERAGE = Coverage(
    bag="/tmp/run/bag",
    messages=20345,
    complete=True,
    text="every tick 0..1000 of 10 per-tick topics recorded (3 repeats)",
    first_tick=0,
    last_tick=1000,
)


def _as_line(node: str, message: str) -> str:
    return LINE.format(node=node, message=message)


def _hear_both_ways(speak: str, events: RunEvents, source: str, message: str, **values) -> None:
    """A status as a node publishes it (its message and typed values), or its log line."""
    if speak == "status":
        events.hear(source, message, event_values(message, **values))
    else:
        events.hear(source, _as_line(source, message))


@pytest.mark.parametrize("speak", ["status", "log"])
def test_status_values_and_log_lines_give_the_same_events(speak):
    shown: list[str] = []
    events = RunEvents(on_progress=shown.append)
    events.hear("plant", "plant ready: lockstep, 1000 Hz, rk4 x1, duration 0.6 s", {"faults": "0"})
    events.hear("plant", _as_line("plant", "plant ready: lockstep, 1000 Hz, rk4 x1, duration 0.6 s"))
    events.hear("recorder", _as_line("recorder", "refused nothing"))
    assert not events.recorder_ready.is_set() and not events.graph_ready.is_set()
    _hear_both_ways(speak, events, "recorder", "recorder ready: /tmp/run/bag")
    assert events.recorder_ready.is_set()
    before = events.progress_at
    time.sleep(0.01)
    _hear_both_ways(speak, events, "plant", "graph ready: running from tick 0")
    assert events.graph_ready.is_set() and events.progress_at > before
    _hear_both_ways(speak, events, "plant", progress_line(0.2), time_s="0.200")
    assert shown == ["0.200"]
    assert events.summary is None and events.coverage is None
    _hear_both_ways(speak, events, "plant", SUMMARY.text(), **SUMMARY.values())
    _hear_both_ways(speak, events, "recorder", COVERAGE.line(), **COVERAGE.values())
    assert (events.summary, events.coverage) == (SUMMARY, COVERAGE)


def test_a_realtime_summary_and_a_bag_with_holes_read_back_from_their_words_and_their_values():
    holes = replace(
        COVERAGE,
        complete=False,
        text="ticks MISSING in the bag: {'/joint_states': 2} (ticks 0..9; 0 repeats)",
        last_tick=9,
    )
    empty = Coverage(bag="/tmp/b", messages=2, complete=False, text="no per-tick topics")
    for figures, words in ((REALTIME, REALTIME.text()), (holes, holes.line()), (empty, empty.line())):
        kind = type(figures)
        assert kind.from_values(figures.values()) == figures
        assert kind.from_values(parse_line(words) or {}) == figures, words
    assert REALTIME.realtime and not SUMMARY.realtime
    assert "commands fresh 59994, stale 5, missing 1 (joint-ticks)" in REALTIME.text()


def test_a_closing_status_missing_a_figure_or_with_a_bad_one_is_no_summary():
    values = SUMMARY.values()
    assert PlantSummary.from_values({k: v for k, v in values.items() if k != "tick"}) is None
    assert PlantSummary.from_values({**values, "resends": "many"}) is None
    events = RunEvents()
    events.hear("plant", "finished at tick 600", {EVENT: "finished", "tick": "600"})
    assert events.summary is None and events.graph_ready.is_set()


def test_each_event_counts_only_from_its_own_node():
    events = RunEvents()
    events.hear("plant", "recording: every ready topic delivers", event_values("recording: x"))
    events.hear("recorder", "graph ready: running from tick 0", event_values("graph ready: x"))
    events.hear("plant", _as_line("plant", "recording: every ready topic delivers"))
    events.hear("plant", _as_line("plant", "holding tick 0 (3 s of 60 s): the recorder has not yet received it"))
    events.hear("recorder", SUMMARY.text(), event_values(SUMMARY.text(), **SUMMARY.values()))
    assert not events.recorder_ready.is_set() and not events.graph_ready.is_set()
    assert events.summary is None


def test_a_status_in_words_whose_values_say_no_event_is_no_event():
    """The nodes act on the typed value, not on the words (a recorder's bag path may hold
    "recording")."""
    events = RunEvents()
    events.hear("recorder", "recording: every ready topic delivers", {"refused_message": "1"})
    assert not events.recorder_ready.is_set()
    with pytest.raises(ValueError):
        event_values("the bag is in /tmp/recording")


def test_a_late_listener_takes_recording_or_progress_for_readiness():
    """A latched status keeps the last few messages: one that joined late may hear the
    recorder's "recording" without its "recorder ready", the plant's progress or its
    closing status without "graph ready"."""
    events = RunEvents()
    events.hear("recorder", "recording: every ready topic delivers", event_values("recording: x"))
    assert events.recorder_ready.is_set()
    events.hear("plant", progress_line(3.0), event_values(progress_line(3.0), time_s="3.000"))
    assert events.graph_ready.is_set()
    finished = RunEvents()
    finished.hear("plant", SUMMARY.text(), event_values(SUMMARY.text(), **SUMMARY.values()))
    assert finished.graph_ready.is_set()


def test_the_last_words_are_read_from_a_log_only_where_the_status_was_not_heard():
    events = RunEvents()
    other = replace(SUMMARY, tick=599)
    log = "\n".join(_as_line("plant", m) for m in ("plant ready: x", other.text(), "shutting down"))
    events.hear_last_words("plant", log)
    assert events.summary == other
    events.hear("plant", SUMMARY.text(), event_values(SUMMARY.text(), **SUMMARY.values()))
    events.hear_last_words("plant", log)
    assert events.summary == SUMMARY  # the status heard wins over the log's line
    events.hear_last_words("recorder", "")  # a recorder whose log has no closing line
    assert events.coverage is None


def test_a_bag_missing_its_last_ticks_is_named_though_the_recorder_saw_no_gap():
    short = replace(COVERAGE, text="every tick 0..982 of 10 per-tick topics recorded (3 repeats)", last_tick=982)
    finished = replace(SUMMARY, tick=1000)
    ended = short.ending_before(finished)
    assert not ended.complete
    assert ended.text.endswith("; but the plant finished at tick 1000: ticks 983..1000 are not in the bag")
    assert COVERAGE.ending_before(finished) is COVERAGE
    assert short.ending_before(None) is short  # no closing status (an interrupted run): nothing to compare
