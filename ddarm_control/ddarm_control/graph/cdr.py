"""The graph's per-tick messages as CDR bytes built from numbers: what rclpy's
``serialize_message`` gives for the same message (but for the padding between fields,
which it leaves as whatever the buffer held and this module writes as zeros), without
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

import numpy as np

#: CDR, little endian (XCDR1), no options
ENCAPSULATION = b"\x00\x01\x00\x00"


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
        self._align(size)  # (Fast CDR aligns an empty sequence's elements too)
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
