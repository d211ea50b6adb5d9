"""A bag read into a ``Tape`` without ROS (the mcap + mcap_ros2 readers only): rows
indexed by the header stamps (tick k = stamp / period), a tick missing from the bag a row
of NaN.

The per-tick topics are read a topic at a time as columns: the messages of the shape the
graph writes them (messages/cdr.py's templates, ``columns``: these joint names, zero
padding) at their fixed offsets, all at once; any other (rclpy's bytes, another
publisher's) through mcap_ros2 one by one, and skipped with a warning where they do not
decode. Decoding every message through mcap_ros2 takes about five times as long
(tests/bench/README.md, "Reading a bag": `bag_read.py`); ddarm_sim/test/test_bag_tape.py
checks the columns against that decoding."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ddarm_control.messages.cdr import ArmStateCdr, DriveStateCdr, JointCommandCdr, JointStateCdr
from ddarm_sim.analysis.tape import Tape, TapeBuilder
from ddarm_sim.recording.bag import BagError, BagFile, Decoder

NAMES = tuple(f"joint_{i}" for i in range(1, 7))
REFERENCE = "/ddarm/reference"
#: the per-tick topics a tape is made of, each read as its template's columns
PER_TICK = {
    "/joint_states": JointStateCdr(NAMES),
    "/ddarm/ground_truth": ArmStateCdr(NAMES),
    "/ddarm/drive_state": DriveStateCdr(NAMES),
}
#: the columns of each (and of a command) a tape takes, as a decoded message names them
#: (a message's stamp is its header's)
COLUMNS = {
    "/joint_states": ("position", "velocity"),
    "/ddarm/ground_truth": ("position", "velocity"),
    "/ddarm/drive_state": ("voltage", "torque", "saturated"),
    "command": ("joint_name", "tick", "reference_id", "feedforward", "brake_active"),
}
#: the columns that hold a value per joint
JOINT_ARRAYS = {"position", "velocity", "voltage", "torque", "saturated"}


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
    read. ``progress(ms, total_ms)``: how much of the span to read has been read, in
    milliseconds of log time."""
    bag = bag if isinstance(bag, BagFile) else BagFile(bag)
    decode = Decoder()
    used = {t for t in bag.topics() if t in PER_TICK or t.endswith("/command")}
    # in the order the recorder wrote them: a topic's messages are in log-time order so too
    # (the log time of a per-tick one is its stamp, its duplicates' too; of a window the
    # last /clock, which does not go back), not the other topics', which are read apart
    if start_ns is None:
        streams = [bag.messages(used | {REFERENCE}, end_ns=end_ns, ordered=False)]
    else:  # references begun before start_ns; then the per-tick topics
        streams = [
            bag.messages({REFERENCE}, end_ns=end_ns, ordered=False),
            bag.messages(used, end_ns=end_ns, start_ns=start_ns, ordered=False),
        ]
    span = _span_ms(bag, start_ns, end_ns)
    shown = -1
    raw: dict[str, tuple] = {}  # topic -> (schema, channel, [bytes] in the bag's order): one channel a topic
    references = _References(start_ns)
    for stream in streams:
        for schema, channel, message in stream:
            if progress is not None and stream is streams[-1]:
                if (ms := min((message.log_time - span[0]) // 1_000_000, span[1])) > shown:
                    shown = ms
                    progress(ms, span[1])
            if channel.topic == REFERENCE:
                msg = decode(schema, channel, message.data)
                if msg is not None:
                    references.add(msg)
            else:
                raw.setdefault(channel.topic, (schema, channel, []))[2].append(message.data)
    if progress is not None and shown < span[1]:  # the end shown once
        progress(span[1], span[1])
    rows = {t: _latest(_read(PER_TICK[t], COLUMNS[t], got, decode)) for t, got in raw.items() if t in PER_TICK}
    commands = [_command_columns(t, got, decode) for t, got in raw.items() if t.endswith("/command")]
    decode.warn(bag.path)
    if not references.windows or "/joint_states" not in rows or not rows["/joint_states"][0].size:
        raise BagError(
            f"{bag}: needs /ddarm/reference and /joint_states to make a tape "
            f"(a bag recorded by `ddarm launch`)"
            + ("" if start_ns is None else f", with /joint_states from {start_ns * 1e-9:g} s on")
        )
    period_ns, first_tick = references.period_ns, references.first_tick
    assert period_ns is not None and first_tick is not None  # from a reference
    stamps = rows["/joint_states"][0]
    ticks = stamps // period_ns
    ticks = ticks[ticks >= first_tick]
    if not ticks.size:
        raise BagError(f"{bag}: no /joint_states from {(start_ns or 0) * 1e-9:g} s on")
    n = int(ticks.max()) + 1 - first_tick
    tb = TapeBuilder(n)
    k = np.arange(first_tick, first_tick + n)
    tb.rows(0, time_s=(k * period_ns) * 1e-9)

    def fill(topic: str, names: dict[str, str], ahead: int = 0) -> None:
        """The tape's columns ``names`` (tape field -> message field) from ``topic``'s
        message stamped ``ahead`` ticks after each row's."""
        at, values = rows.get(topic, (np.zeros(0, np.int64), {}))
        if not at.size:
            return
        row = at // period_ns - ahead - first_tick
        ok = (at % period_ns == 0) & (row >= 0) & (row < n)
        for field, column in names.items():
            tb.cols[field][row[ok]] = values[column][ok]

    fill("/joint_states", {"position": "position", "velocity": "velocity"})
    fill("/ddarm/ground_truth", {"true_position": "position", "true_velocity": "velocity"})
    tb.cols["brake"][:] = 0.0
    tb.cols["saturated"][:] = 0.0  # where no drive state: none saturated
    fill("/ddarm/drive_state", {"voltage": "voltage", "torque": "torque", "saturated": "saturated"}, ahead=1)
    following = np.full((n, 6), references.first_id, dtype=np.int64)  # the reference each servo follows
    for read in commands:
        _commands(read, tb, following, first_tick, references)
    for j in range(6):
        references.sample(following[:, j], k, j, tb.cols["reference_position"], tb.cols["reference_velocity"])
    tape = tb.build()
    for name in ("true_position", "true_velocity"):  # without ground truth: the encoders
        arr = getattr(tape, name)
        src = tape.position if name == "true_position" else tape.velocity
        arr[np.isnan(arr)] = src[np.isnan(arr)]
    return tape


class _References:
    """The references of a bag, window by window as they come: id -> [(start tick,
    position, velocity)], and the plant's period (from the first)."""

    def __init__(self, start_ns: int | None) -> None:
        self.start_ns = start_ns
        self.windows: dict[int, list[tuple[int, np.ndarray, np.ndarray]]] = {}
        self.period_ns: int | None = None
        self.first_tick: int | None = None
        self.first_id = -1

    def add(self, msg) -> None:
        if self.period_ns is None:  # the plant's period, from its first reference
            self.period_ns = int(round(msg.period * 1e9))
            self.first_tick = 0 if self.start_ns is None else -(-self.start_ns // self.period_ns)
            self.first_id = int(msg.reference_id)
        windows = self.windows.setdefault(int(msg.reference_id), [])
        first = self.first_tick
        assert first is not None  # set with the period
        if windows and windows[-1][0] <= first and int(msg.start_tick) <= first:
            windows.pop()  # begun before the first tick analysed, superseded
        position = np.asarray(msg.position, dtype=float).reshape(-1, 6)
        windows.append((int(msg.start_tick), position, np.asarray(msg.velocity, dtype=float).reshape(-1, 6)))

    def sample(self, ids: np.ndarray, k: np.ndarray, j: int, position: np.ndarray, velocity: np.ndarray) -> None:
        """Joint ``j``'s reference at ticks ``k``, each tick's from reference ``ids``: the
        latest window begun by the tick (the first one before its start), its last row
        after its end."""
        for rid in np.unique(ids):
            windows = self.windows[int(rid)]
            rows = np.flatnonzero(ids == rid)
            starts = np.array([w[0] for w in windows])
            which = np.maximum(np.searchsorted(starts, k[rows], side="right") - 1, 0)
            for w in np.unique(which):
                start, pos, vel = windows[w]
                sel = rows[which == w]
                at = np.clip(k[sel] - start, 0, pos.shape[0] - 1)
                position[sel, j], velocity[sel, j] = pos[at, j], vel[at, j]


def _read(template: Any, columns: tuple[str, ...], got: tuple, decode: Decoder, constant: dict | None = None):
    """(stamps in ns, {column: values}) of a topic's messages ``got``
    (schema, channel, [bytes]), in order: those of ``template``'s shape read as its columns (and
    ``constant``'s, the ones its shape fixes), the rest decoded one by one (a message that
    does not decode, or whose arrays are not of six joints, left out)."""
    schema, channel, datas = got
    if template is not None:
        ok, cols = template.columns(datas)
    else:
        ok, cols = np.zeros(len(datas), bool), {}
    parts = []  # (places, stamps, {column: values})
    if cols:
        count = int(ok.sum())
        fixed = {c: np.full(count, v) for c, v in (constant or {}).items()}
        parts.append(
            (np.flatnonzero(ok), cols["sec"].astype(np.int64) * 1_000_000_000 + cols["nanosec"], {**cols, **fixed})
        )
    others = []
    for i in np.flatnonzero(~ok):
        msg = decode(schema, channel, datas[i])
        if msg is not None and all(np.size(getattr(msg, c)) == 6 for c in columns if c in JOINT_ARRAYS):
            others.append((int(i), msg))
    if others:
        stamps = np.array([m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for _, m in others], np.int64)
        values = {c: np.array([getattr(m, c) for _, m in others]) for c in columns}
        parts.append((np.array([i for i, _ in others], np.int64), stamps, values))
    if not parts:
        return np.zeros(0, np.int64), {}
    order = np.argsort(np.concatenate([p for p, _, _ in parts]), kind="stable")  # the bag's order again
    stamps = np.concatenate([st for _, st, _ in parts])[order]
    return stamps, {c: np.concatenate([v[c] for _, _, v in parts])[order] for c in columns}


def _last_of(keys: np.ndarray) -> np.ndarray:
    """The place of each key's last occurrence in ``keys``."""
    return keys.size - 1 - np.unique(keys[::-1], return_index=True)[1]


def _latest(read) -> tuple[np.ndarray, dict]:
    """Of messages with the same stamp, the last in the bag's order."""
    stamps, values = read
    keep = _last_of(stamps)
    return stamps[keep], {c: v[keep] for c, v in values.items()}


def _command_columns(topic: str, got: tuple, decode: Decoder):
    """A command topic's columns (``_read``), its joint's own shape read at once."""
    joint = topic.split("/")[-2]
    template = JointCommandCdr(joint) if joint in NAMES else None
    return _read(template, COLUMNS["command"], got, decode, {"joint_name": joint})


def _commands(read, tb: TapeBuilder, following: np.ndarray, first_tick: int, references: _References) -> None:
    """A command topic's feedforward and brake into the tape (the last command of each
    joint and tick in the bag's order), and from each command's tick on the reference it
    says its servo followed (``following``), where the bag holds that reference."""
    stamps, values = read
    if not stamps.size:
        return
    n = following.shape[0]
    ticks = values["tick"].astype(np.int64)
    for j, name in enumerate(NAMES):
        mine = np.flatnonzero(values["joint_name"] == name)
        if not mine.size:
            continue
        pick = mine[_last_of(ticks[mine])]
        row = ticks[pick] - first_tick
        ok = (row >= 0) & (row < n)
        pick, row = pick[ok], row[ok]
        tb.cols["feedforward"][row, j] = values["feedforward"][pick]
        tb.cols["brake"][row, j] = values["brake_active"][pick].astype(np.float64)
        known = np.array([int(r) in references.windows for r in values["reference_id"][pick]], bool)
        marks = np.full(n, -1, dtype=np.int64)
        marks[row[known]] = values["reference_id"][pick][known]
        at = np.maximum.accumulate(np.where(marks >= 0, np.arange(n), -1))
        following[at >= 0, j] = marks[at[at >= 0]]


def _span_ms(bag: BagFile, start_ns: int | None, end_ns: int | None) -> tuple[int, int]:
    """(first log time to read in ns, how many ms of log time from it to the last)."""
    first = start_ns if start_ns is not None else (bag.start_ns or 0)
    last = bag.end_ns if bag.end_ns is not None else first
    if end_ns is not None:
        last = min(last, end_ns)
    return first, max((last - first) // 1_000_000, 1)
