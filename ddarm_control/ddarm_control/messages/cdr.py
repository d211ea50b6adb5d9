"""The graph's per-tick messages as CDR bytes built from numbers: what rclpy's
``serialize_message`` gives for the same message (but for the padding between fields,
which it leaves as whatever its buffer held and this module writes as zeros, and the
slack rclpy leaves at the end when a sequence is empty), without
building the Python message (rclpy publishes bytes as they are: ``Publisher.publish(bytes)``).

A per-tick message has the same shape every tick (the joint names, an empty frame_id,
arrays of six), so its bytes are a template made once, with the numbers of each tick put
in at fixed offsets (``struct.pack_into``; each array through a numpy view of the
message's one buffer, ``_views``: a /joint_states in 0.6 us where packing each array's
bytes took 1.3, a drive state 1.4 us against 4.1, timeit). In the composed and separate layouts building
the message objects and converting them for DDS was a fifth of the plant's CPU
(tests/bench/README.md). The layout is plain CDR, little endian (the encapsulation
header 00 01 00 00, then each field aligned to its size from the end of that header), as
Fast DDS's ROS 2 type support writes it; ddarm_control/test/test_cdr.py checks every
encoder against rclpy's serialization and deserialization of the same message. The
readers are messages/cdr_reader.py's; a template also reads bytes of its own shape at its
offsets (``read``: a state in ~1 us where the field-by-field reader takes ~5), and a
bag's many at once (``columns``).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

import numpy as np

from .cdr_reader import (
    COMMAND_TAIL,
    ENCAPSULATION,
    STAMP,
    CdrError,
    Command,
    State,
    read_columns,
    read_joint_command,
    read_joint_state,
    stamp_fields,
)

__all__ = [
    "ArmStateCdr",
    "CdrError",
    "ClockCdr",
    "Command",
    "ControllerStateCdr",
    "DriveStateCdr",
    "JointCommandCdr",
    "JointStateCdr",
    "State",
    "TfMessageCdr",
    "read_joint_command",
    "read_joint_state",
]

_POSE = struct.Struct("<7d")
_TICK = struct.Struct("<Q")


class _Template:
    """Bytes of one message shape, written field by field with CDR's alignment; the
    offsets of the fields that change are kept for ``pack_into``."""

    def __init__(self) -> None:
        self.buf = bytearray(ENCAPSULATION)

    def _align(self, size: int) -> None:
        self.buf += bytes(-(len(self.buf) - len(ENCAPSULATION)) % size)

    def scalar(self, fmt: str, value: float | int | bool = 0) -> int:
        """A field of one ``struct`` format character; its offset."""
        size = struct.calcsize(fmt)
        self._align(size)
        at = len(self.buf)
        self.buf += struct.pack("<" + fmt, value)
        return at

    def string(self, text: str) -> None:
        data = text.encode() + b"\x00"
        self.scalar("I", len(data))
        self.buf += data

    def strings(self, texts: Sequence[str]) -> None:
        self.scalar("I", len(texts))
        for text in texts:
            self.string(text)

    def array(self, fmt: str, n: int) -> int:
        """A sequence of ``n`` values of one format character (zeros); its first value's offset."""
        self.scalar("I", n)
        size = struct.calcsize(fmt)
        if n:  # (an empty sequence: its count only, no alignment)
            self._align(size)
        at = len(self.buf)
        self.buf += bytes(size * n)
        return at

    def header(self) -> int:
        """std_msgs/Header with an empty frame_id; the stamp's offset (int32 sec, uint32 nanosec)."""
        at = self.scalar("i")
        self.scalar("I")
        self.string("")
        return at


def _views(buf: bytearray, dtype: str, offsets: Sequence[int], n: int) -> tuple[np.ndarray, ...]:
    """A writable array of ``n`` values of ``dtype`` over ``buf`` at each of ``offsets``:
    a message's arrays are written into its one buffer through these."""
    return tuple(np.frombuffer(buf, dtype=dtype, count=n, offset=at) for at in offsets)


class JointStateCdr:
    """sensor_msgs/JointState of ``names``: stamp, position, velocity, effort."""

    def __init__(self, names: Sequence[str]) -> None:
        t = _Template()
        self.stamp = t.header()
        t.strings(names)
        n = len(names)
        self.position, self.velocity, self.effort = (t.array("d", n) for _ in range(3))
        self.n, self.template, self.names = n, bytes(t.buf), tuple(names)
        self._buf = bytearray(self.template)  # each message is written here, then copied out
        self._arrays = _views(self._buf, "<f8", (self.position, self.velocity, self.effort), n)
        # what lies between the numbers: the names, the arrays' counts and padding
        ends = (self.stamp + 8, self.position + 8 * n, self.velocity + 8 * n)
        self._rows = tuple((at - self.position) // 8 for at in (self.position, self.velocity, self.effort))
        self._fixed = tuple(
            (a, b, self.template[a:b]) for a, b in zip(ends, (self.position, self.velocity, self.effort))
        )

    def columns(self, datas: Sequence[bytes]) -> tuple[np.ndarray, dict]:
        """``read_columns`` of this shape: sec, nanosec, position, velocity, effort."""
        arrays = {"position": self.position, "velocity": self.velocity, "effort": self.effort}
        fields = {**stamp_fields(self.stamp), **{k: (at, "<f8", self.n) for k, at in arrays.items()}}
        return read_columns(self.template, fields, datas)

    def read(self, data: bytes) -> State:
        """``read_joint_state`` of bytes of this shape (these names, as the template
        writes them, padding zeros included) read at the template's offsets; any other
        bytes (other names, rclpy's serialization with its padding) by ``read_joint_state``."""
        if (
            self.n
            and len(data) == len(self.template)
            and data[:4] == ENCAPSULATION
            and all(data[a:b] == f for a, b, f in self._fixed)
        ):
            sec, nanosec = STAMP.unpack_from(data, self.stamp)
            # one view from the first number to the last, the arrays its rows (the counts
            # and padding between them are whole doubles: each array is 8-aligned)
            a, (p, v, e) = self.position, self._rows
            numbers = np.frombuffer(data, dtype="<f8", count=e + self.n, offset=a)
            return State(sec, nanosec, self.names, numbers[p : p + self.n], numbers[v : v + self.n], numbers[e:])
        return read_joint_state(data)

    def encode(self, sec: int, nanosec: int, position, velocity, effort) -> bytes:
        buf, (p, v, e) = self._buf, self._arrays
        STAMP.pack_into(buf, self.stamp, sec, nanosec)
        p[:], v[:], e[:] = position, velocity, effort
        return bytes(buf)


class ControllerStateCdr:
    """control_msgs/JointTrajectoryControllerState of ``names`` as the trajectory node
    fills it: stamp; reference (positions, velocities, accelerations), feedback and error
    (positions, velocities), each a trajectory_msgs/JointTrajectoryPoint with no effort and
    a zero time_from_start; output empty; no multi-DOF joints; speed_scaling_factor 1.
    (rclpy's own bytes of it end in slack, which a strict reader such as rosbags refuses.)"""

    def __init__(self, names: Sequence[str]) -> None:
        t = _Template()
        self.stamp = t.header()
        t.strings(names)
        n = len(names)

        def point(filled: int) -> list[int]:  # positions, velocities, accelerations, effort; time_from_start
            arrays = [t.array("d", n if k < filled else 0) for k in range(4)]
            t.scalar("i")
            t.scalar("I")
            return arrays[:filled]

        self.arrays = [*point(3), *point(2), *point(2)]  # reference, feedback, error
        point(0)  # output
        t.strings([])  # multi_dof_joint_names
        for _ in range(4):  # multi_dof reference, feedback, error, output: empty points
            for _ in range(3):  # transforms, velocities, accelerations: no elements
                t.scalar("I")
            t.scalar("i")
            t.scalar("I")
        t.scalar("d", 1.0)  # speed_scaling_factor
        self.n, self.template = n, bytes(t.buf)
        self._buf = bytearray(self.template)
        self._arrays = _views(self._buf, "<f8", self.arrays, n)

    def encode(self, sec: int, nanosec: int, arrays: Sequence) -> bytes:
        """``arrays``: the reference's positions, velocities, accelerations, then the
        feedback's positions and velocities, then the error's."""
        buf = self._buf
        STAMP.pack_into(buf, self.stamp, sec, nanosec)
        for view, values in zip(self._arrays, arrays, strict=True):
            view[:] = values
        return bytes(buf)


class ArmStateCdr:
    """ddarm_msgs/ArmState of ``names``: stamp, tick, then the arrays of FIELDS."""

    FIELDS = ("position", "velocity", "acceleration", "effort")

    def __init__(self, names: Sequence[str]) -> None:
        t = _Template()
        self.stamp = t.header()
        self.tick = t.scalar("Q")
        t.strings(names)
        n = len(names)
        self.arrays = tuple(t.array("d", n) for _ in self.FIELDS)
        self.n, self.template = n, bytes(t.buf)
        self._buf = bytearray(self.template)
        self._arrays = _views(self._buf, "<f8", self.arrays, n)

    def columns(self, datas: Sequence[bytes]) -> tuple[np.ndarray, dict]:
        """``read_columns`` of this shape: sec, nanosec, tick and the arrays of FIELDS."""
        arrays = {k: (at, "<f8", self.n) for k, at in zip(self.FIELDS, self.arrays)}
        return read_columns(self.template, {**stamp_fields(self.stamp), "tick": (self.tick, "<u8", 1), **arrays}, datas)

    def encode(self, sec: int, nanosec: int, tick: int, position, velocity, acceleration, effort) -> bytes:
        buf, (p, v, a, e) = self._buf, self._arrays
        STAMP.pack_into(buf, self.stamp, sec, nanosec)
        _TICK.pack_into(buf, self.tick, tick)
        p[:], v[:], a[:], e[:] = position, velocity, acceleration, effort
        return bytes(buf)


class DriveStateCdr:
    """ddarm_msgs/DriveState of ``names``: stamp, the float arrays of FLOATS, the bool
    arrays of FLAGS."""

    FLOATS = ("voltage", "torque", "current", "back_emf", "friction")
    FLAGS = ("saturated", "at_limit", "faulted")

    def __init__(self, names: Sequence[str]) -> None:
        t = _Template()
        self.stamp = t.header()
        t.strings(names)
        n = len(names)
        self.floats = tuple(t.array("d", n) for _ in self.FLOATS)
        self.flags = tuple(t.array("?", n) for _ in self.FLAGS)
        self.n, self.template = n, bytes(t.buf)
        self._buf = bytearray(self.template)
        self._floats = _views(self._buf, "<f8", self.floats, n)
        self._flags = _views(self._buf, "?", self.flags, n)

    def columns(self, datas: Sequence[bytes]) -> tuple[np.ndarray, dict]:
        """``read_columns`` of this shape: sec, nanosec, the FLOATS and the FLAGS (0 or 1)."""
        floats = {k: (at, "<f8", self.n) for k, at in zip(self.FLOATS, self.floats)}
        flags = {k: (at, "?", self.n) for k, at in zip(self.FLAGS, self.flags)}
        return read_columns(self.template, {**stamp_fields(self.stamp), **floats, **flags}, datas)

    def encode(self, sec: int, nanosec: int, floats: Sequence, flags: Sequence) -> bytes:
        buf = self._buf
        STAMP.pack_into(buf, self.stamp, sec, nanosec)
        for view, values in zip(self._floats, floats, strict=True):
            view[:] = values
        for view, values in zip(self._flags, flags, strict=True):
            view[:] = values
        return bytes(buf)


class ClockCdr:
    """rosgraph_msgs/Clock."""

    def __init__(self) -> None:
        t = _Template()
        self.stamp = t.scalar("i")
        t.scalar("I")
        self.template = bytes(t.buf)

    def encode(self, sec: int, nanosec: int) -> bytes:
        buf = bytearray(self.template)
        STAMP.pack_into(buf, self.stamp, sec, nanosec)
        return bytes(buf)


class TfMessageCdr:
    """tf2_msgs/TFMessage of one TransformStamped per (parent, child) of ``frames``, all
    with one stamp; each transform's seven numbers (translation x, y, z, rotation x, y,
    z, w) at fixed offsets."""

    def __init__(self, frames: Sequence[tuple[str, str]]) -> None:
        t = _Template()
        t.scalar("I", len(frames))
        self.stamps, self.poses = [], []
        for parent, child in frames:
            self.stamps.append(t.scalar("i"))
            t.scalar("I")
            t.string(parent)
            t.string(child)
            self.poses.append(t.scalar("d"))
            for _ in range(6):
                t.scalar("d")
        self.template = bytes(t.buf)

    def encode(self, sec: int, nanosec: int, poses: Sequence[Sequence[float]]) -> bytes:
        buf = bytearray(self.template)
        for stamp, at, pose in zip(self.stamps, self.poses, poses, strict=True):
            STAMP.pack_into(buf, stamp, sec, nanosec)
            _POSE.pack_into(buf, at, *pose)
        return bytes(buf)


class JointCommandCdr:
    """ddarm_msgs/JointCommand of one joint: stamp, tick, voltage, feedforward, error,
    brake_active, reference_id (the joint name is the template's)."""

    def __init__(self, joint_name: str) -> None:
        t = _Template()
        self.stamp = t.header()
        t.string(joint_name)
        self.tick = t.scalar("Q")
        self.numbers = t.scalar("d")  # voltage, feedforward, error: consecutive doubles
        t.scalar("d")
        t.scalar("d")
        self.brake = t.scalar("?")
        self.reference_id = t.scalar("I")
        assert (self.brake, self.reference_id) == (self.tick + 32, self.tick + 36), "COMMAND_TAIL's layout"
        self.template, self.joint_name = bytes(t.buf), joint_name
        self._fixed = self.template[self.stamp + 8 : self.tick]  # frame_id, joint name, padding

    @property
    def layout(self) -> tuple[bytes, int, int, int, int, int]:
        """The template and where its fields are (stamp, tick, the three doubles, brake,
        reference_id): what the compiled core writes a command into (ddarm_core.CommandLayout)."""
        return self.template, self.stamp, self.tick, self.numbers, self.brake, self.reference_id

    def _own(self, data: bytes) -> tuple | None:
        """The stamp and the fields after the strings of bytes of this template's shape
        (this joint's, as the template writes them, with a bool's byte for brake_active),
        read at its offsets; None for any other bytes."""
        if (
            len(data) == len(self.template)
            and data[:4] == ENCAPSULATION
            and data[self.stamp + 8 : self.tick] == self._fixed
        ):
            tail = COMMAND_TAIL.unpack_from(data, self.tick)
            if tail[4] <= 1:
                return STAMP.unpack_from(data, self.stamp) + tail
        return None

    def columns(self, datas: Sequence[bytes]) -> tuple[np.ndarray, dict]:
        """``read_columns`` of this shape: sec, nanosec, tick, voltage, feedforward, error,
        brake_active (0 or 1), reference_id."""
        numbers = {k: (self.numbers + 8 * i, "<f8", 1) for i, k in enumerate(("voltage", "feedforward", "error"))}
        fields = {
            **stamp_fields(self.stamp),
            "tick": (self.tick, "<u8", 1),
            **numbers,
            "brake_active": (self.brake, "?", 1),
            "reference_id": (self.reference_id, "<u4", 1),
        }
        return read_columns(self.template, fields, datas)

    def read(self, data: bytes) -> Command:
        """``read_joint_command`` of bytes of this shape read at the template's offsets
        (``_own``); any other bytes (another joint's, rclpy's serialization with its
        padding) by ``read_joint_command``."""
        own = self._own(data)
        if own is None:
            return read_joint_command(data)
        sec, nanosec, tick, voltage, feedforward, error, brake, reference_id = own
        return Command(sec, nanosec, self.joint_name, tick, voltage, feedforward, error, bool(brake), reference_id)

    def read_applied(self, data: bytes) -> tuple[str, int, int, float]:
        """What the plant applies of a command, read as ``read`` reads it (and refused,
        CdrError, where ``read`` refuses it): (joint name, stamp in ns, tick, voltage),
        no Command built."""
        own = self._own(data)
        if own is None:
            c = read_joint_command(data)
            return c.joint_name, c.sec * 1_000_000_000 + c.nanosec, c.tick, c.voltage
        return self.joint_name, own[0] * 1_000_000_000 + own[1], own[2], own[3]

    def encode(
        self,
        sec: int,
        nanosec: int,
        tick: int,
        voltage: float,
        feedforward: float,
        error: float,
        brake_active: bool,
        reference_id: int,
    ) -> bytes:
        buf = bytearray(self.template)
        STAMP.pack_into(buf, self.stamp, sec, nanosec)
        # tick to reference_id are consecutive, as the reader's COMMAND_TAIL reads them
        COMMAND_TAIL.pack_into(buf, self.tick, tick, voltage, feedforward, error, bool(brake_active), reference_id)
        return bytes(buf)
