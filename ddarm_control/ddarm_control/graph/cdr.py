"""The graph's per-tick messages as CDR bytes built from numbers: what rclpy's
``serialize_message`` gives for the same message (but for the padding between fields,
which it leaves as whatever its buffer held and this module writes as zeros, and the
slack rclpy leaves at the end when a sequence is empty), without
building the Python message (rclpy publishes bytes as they are: ``Publisher.publish(bytes)``).

A per-tick message has the same shape every tick (the joint names, an empty frame_id,
arrays of six), so its bytes are a template made once, with the numbers of each tick put
in at fixed offsets (``struct.pack_into``). In the composed and separate layouts building
the message objects and converting them for DDS was a fifth of the plant's CPU
(tests/bench/README.md). The layout is plain CDR, little endian (the encapsulation
header 00 01 00 00, then each field aligned to its size from the end of that header), as
Fast DDS's ROS 2 type support writes it; ddarm_control/test/test_cdr.py checks every
encoder against rclpy's serialization and deserialization of the same message.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

#: CDR, little endian (XCDR1), no options
ENCAPSULATION = b"\x00\x01\x00\x00"


class CdrError(ValueError):
    """Bytes that are not a CDR message of the expected type (said with where and why)."""


_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_POSE = struct.Struct("<7d")
#: a JointCommand after its strings, from an 8-aligned offset: tick, voltage,
#: feedforward, error, brake_active (a byte), padding to 4, reference_id
_COMMAND_TAIL = struct.Struct("<QdddB3xI")


class _Reader:
    """Fields read in order from CDR bytes, with the alignment ``_Template`` writes."""

    def __init__(self, data: bytes) -> None:
        if data[:2] != ENCAPSULATION[:2] or len(data) < len(ENCAPSULATION):
            raise CdrError(f"not little-endian CDR (encapsulation {data[:4].hex(' ') or 'missing'})")
        self.data, self.at = data, len(ENCAPSULATION)

    def align(self, size: int) -> None:
        self.at += -(self.at - len(ENCAPSULATION)) % size

    def _fits(self, size: int) -> None:
        if self.at + size > len(self.data):
            raise CdrError(f"ends at byte {len(self.data)}, inside a field at byte {self.at}")

    def u32(self) -> int:
        self.align(4)
        self._fits(4)
        (value,) = _U32.unpack_from(self.data, self.at)
        self.at += 4
        return value

    def stamp(self) -> tuple[int, int]:
        """A std_msgs/Header's stamp (its frame_id read and dropped)."""
        self._fits(8)  # (the header is the first field: aligned)
        sec, nanosec = _STAMP.unpack_from(self.data, self.at)
        self.at += 8
        self.string()
        return sec, nanosec

    def string(self) -> str:
        n = self.u32()
        end = self.at + n
        if n == 0 or end > len(self.data) or self.data[end - 1] != 0:
            raise CdrError(f"a string of {n} bytes at byte {self.at} does not fit or is not terminated")
        try:
            # up to its first NUL, as rclpy reads it (a C string)
            text = self.data[self.at : end - 1].split(b"\x00", 1)[0].decode()
        except UnicodeDecodeError as exc:
            raise CdrError(f"a string at byte {self.at} is not UTF-8") from exc
        self.at = end
        return text

    def strings(self) -> tuple[str, ...]:
        n = self.u32()
        if 5 * n > len(self.data) - self.at:  # each at least a length and its terminator
            raise CdrError(f"{n} strings cannot fit in the {len(self.data) - self.at} bytes left")
        return tuple(self.string() for _ in range(n))

    def doubles(self) -> np.ndarray:
        n = self.u32()
        if n:
            self.align(8)
        end = self.at + 8 * n
        if end > len(self.data):
            raise CdrError(f"{n} doubles at byte {self.at} go past the end (byte {len(self.data)})")
        values = np.frombuffer(self.data, dtype="<f8", count=n, offset=self.at)
        self.at = end
        return values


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


def _f64(values: np.ndarray) -> bytes:
    return np.ascontiguousarray(values, dtype="<f8").tobytes()


def _bools(values: np.ndarray) -> bytes:
    return np.ascontiguousarray(values, dtype=bool).tobytes()


class JointStateCdr:
    """sensor_msgs/JointState of ``names``: stamp, position, velocity, effort."""

    def __init__(self, names: Sequence[str]) -> None:
        t = _Template()
        self.stamp = t.header()
        t.strings(names)
        n = len(names)
        self.position, self.velocity, self.effort = (t.array("d", n) for _ in range(3))
        self.n, self.template = n, bytes(t.buf)

    def encode(self, sec: int, nanosec: int, position, velocity, effort) -> bytes:
        buf = bytearray(self.template)
        struct.pack_into("<iI", buf, self.stamp, sec, nanosec)
        n8 = 8 * self.n
        for at, values in ((self.position, position), (self.velocity, velocity), (self.effort, effort)):
            buf[at : at + n8] = _f64(values)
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

    def encode(self, sec: int, nanosec: int, arrays: Sequence) -> bytes:
        """``arrays``: the reference's positions, velocities, accelerations, then the
        feedback's positions and velocities, then the error's."""
        buf = bytearray(self.template)
        struct.pack_into("<iI", buf, self.stamp, sec, nanosec)
        n8 = 8 * self.n
        for at, values in zip(self.arrays, arrays, strict=True):
            buf[at : at + n8] = _f64(values)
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

    def encode(self, sec: int, nanosec: int, tick: int, position, velocity, acceleration, effort) -> bytes:
        buf = bytearray(self.template)
        struct.pack_into("<iI", buf, self.stamp, sec, nanosec)
        struct.pack_into("<Q", buf, self.tick, tick)
        n8 = 8 * self.n
        for at, values in zip(self.arrays, (position, velocity, acceleration, effort), strict=True):
            buf[at : at + n8] = _f64(values)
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

    def encode(self, sec: int, nanosec: int, floats: Sequence, flags: Sequence) -> bytes:
        buf = bytearray(self.template)
        struct.pack_into("<iI", buf, self.stamp, sec, nanosec)
        n8 = 8 * self.n
        for at, values in zip(self.floats, floats, strict=True):
            buf[at : at + n8] = _f64(values)
        for at, values in zip(self.flags, flags, strict=True):
            buf[at : at + self.n] = _bools(values)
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
        struct.pack_into("<iI", buf, self.stamp, sec, nanosec)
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
            _STAMP.pack_into(buf, stamp, sec, nanosec)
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
        self.template = bytes(t.buf)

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
        struct.pack_into("<iI", buf, self.stamp, sec, nanosec)
        struct.pack_into("<Qddd", buf, self.tick, tick, voltage, feedforward, error)
        struct.pack_into("<?", buf, self.brake, brake_active)
        struct.pack_into("<I", buf, self.reference_id, reference_id)
        return bytes(buf)


class Command(NamedTuple):
    """The fields of a ddarm_msgs/JointCommand the plant uses, and the rest."""

    sec: int
    nanosec: int
    joint_name: str
    tick: int
    voltage: float
    feedforward: float
    error: float
    brake_active: bool
    reference_id: int


def read_joint_command(data: bytes) -> Command:
    """A ddarm_msgs/JointCommand's fields from its CDR bytes; CdrError if they are not one."""
    r = _Reader(data)
    sec, nanosec = r.stamp()
    joint = r.string()
    r.align(8)
    r._fits(_COMMAND_TAIL.size)
    tick, voltage, feedforward, error, brake, reference_id = _COMMAND_TAIL.unpack_from(data, r.at)
    if brake > 1:
        raise CdrError(f"brake_active is byte {brake}, not a bool")
    return Command(sec, nanosec, joint, tick, voltage, feedforward, error, bool(brake), reference_id)


class State(NamedTuple):
    """A sensor_msgs/JointState's fields (the arrays read-only views of the bytes)."""

    sec: int
    nanosec: int
    name: tuple[str, ...]
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


def read_joint_state(data: bytes) -> State:
    """A sensor_msgs/JointState's fields from its CDR bytes; CdrError if they are not one."""
    r = _Reader(data)
    sec, nanosec = r.stamp()
    return State(sec, nanosec, r.strings(), r.doubles(), r.doubles(), r.doubles())
