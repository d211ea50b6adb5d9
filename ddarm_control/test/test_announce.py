"""What the launcher makes of the recorder's and the plant's words, heard as status
messages or as the lines of their logs (rcutils' default console format)."""

from __future__ import annotations

import time

from ddarm_control.graph.announce import RunEvents

LINE = "[INFO] [1765970000.123456789] [{node}]: {message}"


def _as_line(node: str, message: str) -> str:
    return LINE.format(node=node, message=message)


def test_status_messages_and_log_lines_give_the_same_events():
    for speak in (lambda node, m: m, _as_line):
        shown: list[str] = []
        events = RunEvents(on_progress=shown.append)
        events.hear("plant", speak("plant", "plant ready: lockstep, 1000 Hz, rk4 x1, duration 0.6 s"))
        events.hear("recorder", speak("recorder", "refused nothing"))
        assert not events.recorder_ready.is_set() and not events.graph_ready.is_set()
        events.hear("recorder", speak("recorder", "recorder ready: /tmp/run/bag"))
        assert events.recorder_ready.is_set()
        before = events.progress_at
        time.sleep(0.01)
        events.hear("plant", speak("plant", "graph ready: running from tick 0"))
        assert events.graph_ready.is_set() and events.progress_at > before
        events.hear("plant", speak("plant", "progress: t = 0.200 s simulated"))
        assert shown == ["0.200"]


def test_each_word_counts_only_from_its_own_node():
    events = RunEvents()
    events.hear("plant", "recording: every ready topic delivers")  # not the plant's word
    events.hear("recorder", "graph ready: running from tick 0")  # nor the recorder's
    events.hear("plant", "holding tick 0 (3 s of 60 s): the recorder has not yet received every per-tick topic")
    assert not events.recorder_ready.is_set() and not events.graph_ready.is_set()


def test_a_late_listener_takes_recording_or_progress_for_readiness():
    """A latched status keeps the last few messages: one that joined late may hear the
    recorder's "recording" without its "recorder ready", the plant's progress or its
    closing line without "graph ready"."""
    events = RunEvents()
    events.hear("recorder", "recording: every ready topic delivers")
    assert events.recorder_ready.is_set()
    events.hear("plant", "progress: t = 3.000 s simulated")
    assert events.graph_ready.is_set()
    finished = RunEvents()
    finished.hear(
        "plant",
        "finished at tick 600 (0.6 s simulated), 3 re-sends, 0 holds for the recorder, "
        "0 plant stalls excused, tick wall p50 0.100 ms p99 0.300 ms, cpu 1.00 s",
    )
    assert finished.graph_ready.is_set()


def test_a_bag_missing_its_last_ticks_is_named_though_the_recorder_saw_no_gap():
    from ddarm_control.graph.announce import finished_line, missing_tail

    finished = finished_line(1000, 1.0, 0, 0, 0, "", 0.5, 1.0, 2.0)
    short = "every tick 0..982 of 10 per-tick topics recorded (3 repeats)"
    assert missing_tail(short, finished) == "but the plant finished at tick 1000: ticks 983..1000 are not in the bag"
    assert missing_tail("every tick 0..1000 of 10 per-tick topics recorded (3 repeats)", finished) == ""
    assert missing_tail(short, "") == ""  # no closing status (an interrupted run): nothing to compare
    assert missing_tail("ticks MISSING: {...}", finished) == ""  # the recorder already names its gaps
