"""The per-tick messages' CDR built from numbers (graph/cdr.py) against rclpy's own type
support (the second formulation: what Fast DDS serializes with), for random numbers,
names and stamps: as long as rclpy's bytes of the same message, read back by rclpy as
that message, and equal to rclpy's bytes at every byte it writes non-zero (rclpy leaves
the padding between fields as its buffer held it; graph/cdr.py writes zeros there)."""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from ddarm_control.graph.cdr import ArmStateCdr, ClockCdr, DriveStateCdr, JointCommandCdr, JointStateCdr
from ddarm_msgs.msg import ArmState, DriveState, JointCommand

NAMES = st.lists(st.text(st.characters(codec="utf-8", exclude_characters="\x00"), max_size=9), min_size=0, max_size=7)
SEC = st.integers(0, 2**31 - 1)
NANOSEC = st.integers(0, 10**9 - 1)
FLOATS = st.floats(allow_nan=False, width=64)


def assert_same_message(ours: bytes, msg) -> None:
    theirs = serialize_message(msg)
    assert len(ours) == len(theirs)
    assert deserialize_message(ours, type(msg)) == msg
    assert all(a == b for a, b in zip(ours, theirs, strict=True) if a), (ours.hex(" "), theirs.hex(" "))


def _arrays(n: int, k: int, draw) -> list[np.ndarray]:
    return [np.array(draw(st.lists(FLOATS, min_size=n, max_size=n)), dtype=float) for _ in range(k)]


@settings(max_examples=200, deadline=None)
@given(names=NAMES, sec=SEC, nanosec=NANOSEC, data=st.data())
def test_joint_state_bytes_are_rclpys(names, sec, nanosec, data):
    position, velocity, effort = _arrays(len(names), 3, data.draw)
    msg = JointState(name=names, position=position.tolist(), velocity=velocity.tolist(), effort=effort.tolist())
    msg.header.stamp = Time(sec=sec, nanosec=nanosec)
    assert_same_message(JointStateCdr(names).encode(sec, nanosec, position, velocity, effort), msg)


@settings(max_examples=200, deadline=None)
@given(names=NAMES, sec=SEC, nanosec=NANOSEC, tick=st.integers(0, 2**64 - 1), data=st.data())
def test_arm_state_bytes_are_rclpys(names, sec, nanosec, tick, data):
    arrays = _arrays(len(names), 4, data.draw)
    msg = ArmState(tick=tick, name=names, **{f: a.tolist() for f, a in zip(ArmStateCdr.FIELDS, arrays, strict=True)})
    msg.header.stamp = Time(sec=sec, nanosec=nanosec)
    assert_same_message(ArmStateCdr(names).encode(sec, nanosec, tick, *arrays), msg)


@settings(max_examples=200, deadline=None)
@given(names=NAMES, sec=SEC, nanosec=NANOSEC, data=st.data())
def test_drive_state_bytes_are_rclpys(names, sec, nanosec, data):
    n = len(names)
    floats = _arrays(n, 5, data.draw)
    flags = [np.array(data.draw(st.lists(st.booleans(), min_size=n, max_size=n)), dtype=bool) for _ in range(3)]
    fields = dict(zip(DriveStateCdr.FLOATS, floats, strict=True)) | dict(zip(DriveStateCdr.FLAGS, flags, strict=True))
    msg = DriveState(name=names, **{f: a.tolist() for f, a in fields.items()})
    msg.header.stamp = Time(sec=sec, nanosec=nanosec)
    assert_same_message(DriveStateCdr(names).encode(sec, nanosec, floats, flags), msg)


@given(sec=SEC, nanosec=NANOSEC)
def test_clock_bytes_are_rclpys(sec, nanosec):
    assert_same_message(ClockCdr().encode(sec, nanosec), Clock(clock=Time(sec=sec, nanosec=nanosec)))


@settings(max_examples=200, deadline=None)
@given(
    joint=st.text(st.characters(codec="utf-8", exclude_characters="\x00"), max_size=12),
    sec=SEC,
    nanosec=NANOSEC,
    tick=st.integers(0, 2**64 - 1),
    numbers=st.tuples(FLOATS, FLOATS, FLOATS),
    brake=st.booleans(),
    reference_id=st.integers(0, 2**32 - 1),
)
def test_joint_command_bytes_are_rclpys(joint, sec, nanosec, tick, numbers, brake, reference_id):
    voltage, feedforward, error = numbers
    msg = JointCommand(
        joint_name=joint,
        tick=tick,
        voltage=voltage,
        feedforward=feedforward,
        error=error,
        brake_active=brake,
        reference_id=reference_id,
    )
    msg.header.stamp = Time(sec=sec, nanosec=nanosec)
    ours = JointCommandCdr(joint).encode(sec, nanosec, tick, voltage, feedforward, error, brake, reference_id)
    assert_same_message(ours, msg)
