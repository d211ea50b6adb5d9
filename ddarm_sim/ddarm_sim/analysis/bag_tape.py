"""A bag read into a ``Tape`` without ROS (the mcap + mcap_ros2 readers only): rows
indexed by the header stamps (tick k = stamp / period), a tick missing from the bag a row
of NaN."""

from __future__ import annotations

import bisect
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ddarm_control.ticks import stamp_ns
from ddarm_sim.analysis.tape import Tape, TapeBuilder
from ddarm_sim.recording.bag import BagError, BagFile

NAMES = tuple(f"joint_{i}" for i in range(1, 7))


def bag_to_tape(
    bag: Path | BagFile,
    end_ns: int | None = None,
    start_ns: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Tape:
    """A launched run's tape; with ``start_ns`` / ``end_ns``, of its ticks in that time
    only (its first row: the first tick at or after ``start_ns``; the bag is read from its
    start up to ``end_ns``, the per-tick topics from ``start_ns``; of the references, only
    the windows those ticks use are kept). A bag may hold several references (a user's
    trajectories on /ddarm/joint_trajectory): each tick of each joint is analysed against
    the reference its servo followed there (the command's reference_id; ticks without a
    command: the last reference known before them). Only the topics a tape is made of are
    decoded. ``progress(ms, total_ms)``: how much of the span to read has been read, in
    milliseconds of log time."""
    bag = bag if isinstance(bag, BagFile) else BagFile(bag)
    rows: dict[str, dict[int, Any]] = {}  # topic -> stamp -> message
    # id -> its windows in order (start tick, position, velocity): a reference comes in windows
    references: dict[int, list[tuple[int, np.ndarray, np.ndarray]]] = {}
    first_reference: int | None = None
    period_ns: int | None = None
    servo: dict[tuple[int, int], Any] = {}  # (joint, tick) -> its command
    per_tick = ("/joint_states", "/ddarm/ground_truth", "/ddarm/drive_state")
    # what a tape is made of: the references, the per-tick topics, the servos' commands
    used = {t for t in bag.topics() if t in per_tick or t.endswith("/command")}
    if start_ns is None:
        streams = [bag.decoded(used | {"/ddarm/reference"}, end_ns=end_ns)]
    else:  # references begun before start_ns; then the per-tick topics
        streams = [
            bag.decoded({"/ddarm/reference"}, end_ns=end_ns),
            bag.decoded(used, end_ns=end_ns, start_ns=start_ns),
        ]
    span = _span_ms(bag, start_ns, end_ns)
    shown = -1
    first_tick: int | None = None
    for stream in streams:
        for topic, log_ns, msg in stream:
            if (
                progress is not None
                and stream is streams[-1]
                and (ms := min((log_ns - span[0]) // 1_000_000, span[1])) > shown
            ):
                shown = ms
                progress(ms, span[1])
            if topic == "/ddarm/reference":
                if period_ns is None:  # the plant's period, from its first reference
                    period_ns = int(round(msg.period * 1e9))
                    first_tick = 0 if start_ns is None else -(-start_ns // period_ns)
                assert first_tick is not None
                windows = references.setdefault(int(msg.reference_id), [])
                if windows and windows[-1][0] <= first_tick and int(msg.start_tick) <= first_tick:
                    windows.pop()  # begun before the first tick analysed, superseded
                windows.append(
                    (
                        int(msg.start_tick),
                        np.asarray(msg.position, dtype=float).reshape(-1, 6),
                        np.asarray(msg.velocity, dtype=float).reshape(-1, 6),
                    )
                )
                first_reference = first_reference if first_reference is not None else int(msg.reference_id)
            elif topic in per_tick:
                rows.setdefault(topic, {})[stamp_ns(msg.header.stamp)] = msg
            elif topic.endswith("/command"):
                servo[(NAMES.index(msg.joint_name), int(msg.tick))] = msg
    if progress is not None and shown < span[1]:  # the end shown once
        progress(span[1], span[1])
    if not references or "/joint_states" not in rows:
        raise BagError(
            f"{bag}: needs /ddarm/reference and /joint_states to make a tape "
            f"(a bag recorded by `ddarm launch`)"
            + ("" if start_ns is None else f", with /joint_states from {start_ns * 1e-9:g} s on")
        )
    assert period_ns is not None and first_tick is not None and first_reference is not None  # from a reference
    ticks = sorted(t // period_ns for t in rows["/joint_states"] if t // period_ns >= first_tick)
    if not ticks:
        raise BagError(f"{bag}: no /joint_states from {(start_ns or 0) * 1e-9:g} s on")
    n = ticks[-1] + 1 - first_tick
    tb = TapeBuilder(n)
    following = [first_reference] * 6  # per joint: the reference its servo follows
    starts = {rid: [w[0] for w in windows] for rid, windows in references.items()}

    def reference_at(k: int, j: int) -> tuple[float, float]:
        """The latest window of the followed reference begun by tick k (its first before)."""
        windows = references[following[j]]
        start, pos, vel = windows[max(bisect.bisect_right(starts[following[j]], k) - 1, 0)]
        row = min(max(k - start, 0), pos.shape[0] - 1)
        return pos[row, j], vel[row, j]

    for k in range(first_tick, first_tick + n):
        t_ns = k * period_ns
        for j in range(6):
            st = servo.get((j, k))
            if st is not None and int(st.reference_id) in references:
                following[j] = int(st.reference_id)
        ref_pos, ref_vel = np.array([reference_at(k, j) for j in range(6)]).T
        js = rows["/joint_states"].get(t_ns)
        gt = rows.get("/ddarm/ground_truth", {}).get(t_ns)
        nxt = rows.get("/ddarm/drive_state", {}).get(t_ns + period_ns)
        values = dict(time_s=t_ns * 1e-9, reference_position=ref_pos, reference_velocity=ref_vel)
        if js is not None:
            values.update(position=np.array(js.position), velocity=np.array(js.velocity))
        if gt is not None:
            values.update(true_position=np.array(gt.position), true_velocity=np.array(gt.velocity))
        if nxt is not None:
            values.update(voltage=np.array(nxt.voltage), torque=np.array(nxt.torque))
        ff = np.full(6, np.nan)
        brake = np.zeros(6)
        sat = np.zeros(6)
        for j in range(6):
            st = servo.get((j, k))
            if st is not None:
                ff[j], brake[j] = st.feedforward, float(st.brake_active)
        if nxt is not None:
            sat = np.array(nxt.saturated, dtype=np.float64)
        values.update(feedforward=ff, brake=brake, saturated=sat)
        tb.row(k - first_tick, **values)
    tape = tb.build()
    for name in ("true_position", "true_velocity"):  # without ground truth: the encoders
        arr = getattr(tape, name)
        src = tape.position if name == "true_position" else tape.velocity
        arr[np.isnan(arr)] = src[np.isnan(arr)]
    return tape


def _span_ms(bag: BagFile, start_ns: int | None, end_ns: int | None) -> tuple[int, int]:
    """(first log time to read in ns, how many ms of log time from it to the last)."""
    first = start_ns if start_ns is not None else (bag.start_ns or 0)
    last = bag.end_ns if bag.end_ns is not None else first
    if end_ns is not None:
        last = min(last, end_ns)
    return first, max((last - first) // 1_000_000, 1)
