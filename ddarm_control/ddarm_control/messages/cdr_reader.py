"""Reading the graph's per-tick messages from their CDR bytes, field by field, with the
alignment messages/cdr.py's templates write (and rclpy's serializer, whose padding may hold
anything: it is skipped, never read): a command's fields in ~2 us against ~27 us for
rclpy's ``deserialize_message``. Bytes that are no such message are a ``CdrError`` saying
where and why; ddarm_control/test/test_cdr.py checks the readers against rclpy's
deserialization of random and mutated bytes. Many messages of one template's shape are
read at once by ``read_columns`` (a bag's per-tick topic: ``columns`` of cdr.py's templates)."""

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
#: a stamp: int32 sec, uint32 nanosec (std_msgs/Header.stamp, rosgraph_msgs/Clock.clock)
STAMP = struct.Struct("<iI")
#: a JointCommand after its strings, from an 8-aligned offset: tick, voltage,
#: feedforward, error, brake_active (a byte), padding to 4, reference_id
COMMAND_TAIL = struct.Struct("<QdddB3xI")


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
        sec, nanosec = STAMP.unpack_from(self.data, self.at)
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
    r._fits(COMMAND_TAIL.size)
    tick, voltage, feedforward, error, brake, reference_id = COMMAND_TAIL.unpack_from(data, r.at)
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


#: a field of a template read as a column (``columns``): (offset, numpy dtype, count)
Field = tuple[int, str, int]


def stamp_fields(at: int) -> dict[str, Field]:
    """A header's stamp at ``at`` as two columns."""
    return {"sec": (at, "<i4", 1), "nanosec": (at + 4, "<u4", 1)}


def read_columns(template: bytes, fields: dict[str, Field], datas: Sequence[bytes]) -> tuple[np.ndarray, dict]:
    """Many messages of one template's shape read at once (a bag's per-tick topic): which
    of ``datas`` have its shape (its length, and its bytes wherever ``fields`` are not: the
    encapsulation, names, counts and zero padding), and for those, in their order, each
    field's values (a count of 1: one value a message, else a row of ``count``). A bool
    field ("?") must hold 0 or 1. The rest (another shape, rclpy's padding) is the
    caller's to read another way."""
    n = len(template)
    same = np.fromiter((len(d) == n for d in datas), bool, len(datas))
    if not same.any():
        return same, {}
    rows = np.frombuffer(b"".join(d for d, ok in zip(datas, same) if ok), np.uint8).reshape(-1, n)
    fixed = np.ones(n, bool)
    for at, dtype, count in fields.values():
        fixed[at : at + np.dtype(dtype).itemsize * count] = False
    ok = (rows[:, fixed] == np.frombuffer(template, np.uint8)[fixed]).all(axis=1)
    for at, dtype, count in fields.values():
        if dtype == "?":
            ok &= (rows[:, at : at + count] <= 1).all(axis=1)
    rows = rows[ok]
    out = {}
    for name, (at, dtype, count) in fields.items():
        size = np.dtype(dtype).itemsize
        values = np.ascontiguousarray(rows[:, at : at + size * count]).view(np.dtype(dtype))
        values = values.reshape(rows.shape[0], count)
        out[name] = values[:, 0] if count == 1 else values
    same[same] = ok
    return same, out
