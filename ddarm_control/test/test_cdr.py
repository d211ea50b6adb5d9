"""The per-tick messages' CDR built from numbers (messages/cdr.py) against rclpy's own type
support (the second formulation: what Fast DDS serializes with), for random numbers,
names and stamps: as long as rclpy's bytes of the same message, read back by rclpy as
that message, and equal to rclpy's bytes at every byte it writes non-zero (rclpy leaves
the padding between fields as its buffer held it; messages/cdr.py writes zeros there)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from builtin_interfaces.msg import Time
from hypothesis import example, given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from ddarm_control.messages.cdr import (
    ArmStateCdr,
    CdrError,
    ClockCdr,
    Command,
    ControllerStateCdr,
    DriveStateCdr,
    JointCommandCdr,
    JointStateCdr,
    TfMessageCdr,
    read_joint_command,
    read_joint_state,
)
from ddarm_msgs.msg import ArmState, DriveState, JointCommand

NAMES = st.lists(st.text(st.characters(codec="utf-8", exclude_characters="\x00"), max_size=9), min_size=0, max_size=7)
SEC = st.integers(0, 2**31 - 1)
NANOSEC = st.integers(0, 10**9 - 1)
FLOATS = st.floats(allow_nan=False, width=64)


def assert_same_message(ours: bytes, msg) -> None:
    theirs = serialize_message(msg)
    # rclpy's buffer is its size estimate, which holds slack after the message when a
    # sequence is empty (its elements' alignment counted, not written)
    fields = [getattr(msg, f) for f in msg.get_fields_and_field_types()]
    empty = any(not isinstance(v, str) and hasattr(v, "__len__") and len(v) == 0 for v in fields)
    assert len(ours) == len(theirs) or empty and len(ours) < len(theirs)
    assert deserialize_message(ours, type(msg)) == msg
    assert all(a == b for a, b in zip(ours, theirs) if a), (ours.hex(" "), theirs.hex(" "))


def _arrays(n: int, k: int, draw) -> list[np.ndarray]:
    return [np.array(draw(st.lists(FLOATS, min_size=n, max_size=n)), dtype=float) for _ in range(k)]


@settings(deadline=None)
@given(names=NAMES, sec=SEC, nanosec=NANOSEC, data=st.data())
def test_joint_state_bytes_are_rclpys(names, sec, nanosec, data):
    position, velocity, effort = _arrays(len(names), 3, data.draw)
    msg = JointState(name=names, position=position.tolist(), velocity=velocity.tolist(), effort=effort.tolist())
    msg.header.stamp = Time(sec=sec, nanosec=nanosec)
    assert_same_message(JointStateCdr(names).encode(sec, nanosec, position, velocity, effort), msg)


@settings(deadline=None)
@given(names=NAMES, sec=SEC, nanosec=NANOSEC, tick=st.integers(0, 2**64 - 1), data=st.data())
def test_arm_state_bytes_are_rclpys(names, sec, nanosec, tick, data):
    arrays = _arrays(len(names), 4, data.draw)
    msg = ArmState(tick=tick, name=names, **{f: a.tolist() for f, a in zip(ArmStateCdr.FIELDS, arrays, strict=True)})
    msg.header.stamp = Time(sec=sec, nanosec=nanosec)
    assert_same_message(ArmStateCdr(names).encode(sec, nanosec, tick, *arrays), msg)


@settings(deadline=None)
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


@settings(deadline=None)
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


FRAME = st.text(st.characters(codec="utf-8", exclude_characters="\x00"), max_size=9)


@settings(deadline=None)
@given(frames=st.lists(st.tuples(FRAME, FRAME), max_size=7), sec=SEC, nanosec=NANOSEC, data=st.data())
def test_tf_message_bytes_are_rclpys(frames, sec, nanosec, data):
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage

    poses = [data.draw(st.lists(FLOATS, min_size=7, max_size=7)) for _ in frames]
    msg = TFMessage()
    for (parent, child), pose in zip(frames, poses):
        t = TransformStamped(child_frame_id=child)
        t.header.frame_id, t.header.stamp = parent, Time(sec=sec, nanosec=nanosec)
        v, r = t.transform.translation, t.transform.rotation
        v.x, v.y, v.z, r.x, r.y, r.z, r.w = pose
        msg.transforms.append(t)
    assert_same_message(TfMessageCdr(frames).encode(sec, nanosec, poses), msg)


# -- reading: rclpy's bytes back, and bytes that are no message -----------------------
@settings(deadline=None)
@given(names=NAMES, sec=st.integers(-(2**31), 2**31 - 1), nanosec=NANOSEC, data=st.data())
def test_a_joint_state_reads_back_as_rclpy_wrote_it(names, sec, nanosec, data):
    position, velocity, effort = _arrays(len(names), 3, data.draw)
    msg = JointState(name=names, position=position.tolist(), velocity=velocity.tolist(), effort=effort.tolist())
    msg.header.stamp = Time(sec=sec, nanosec=nanosec)
    msg.header.frame_id = data.draw(st.text(max_size=5).filter(lambda t: "\x00" not in t))
    got = read_joint_state(serialize_message(msg))
    assert (got.sec, got.nanosec, list(got.name)) == (sec, nanosec, names)
    for ours, theirs in ((got.position, position), (got.velocity, velocity), (got.effort, effort)):
        np.testing.assert_array_equal(ours, theirs)


@settings(deadline=None)
@given(
    joint=st.text(max_size=12).filter(lambda t: "\x00" not in t),
    tick=st.integers(0, 2**64 - 1),
    numbers=st.tuples(FLOATS, FLOATS, FLOATS),
    brake=st.booleans(),
    reference_id=st.integers(0, 2**32 - 1),
)
def test_a_joint_command_reads_back_as_rclpy_wrote_it(joint, tick, numbers, brake, reference_id):
    msg = JointCommand(joint_name=joint, tick=tick, brake_active=brake, reference_id=reference_id)
    msg.voltage, msg.feedforward, msg.error = numbers
    msg.header.stamp = Time(sec=7, nanosec=1000)
    got = read_joint_command(serialize_message(msg))
    assert got == Command(7, 1000, joint, tick, *numbers, brake, reference_id)


def _mutations():
    """Valid messages' bytes cut short, with bytes flipped or appended, or random bytes."""
    msg = JointCommand(joint_name="joint_4", tick=12, voltage=1.5, reference_id=3)
    msg.header.stamp = Time(sec=1, nanosec=2)
    state = JointState(name=["joint_1", "joint_2"], position=[1.0, 2.0], velocity=[3.0, 4.0], effort=[0.0, 1.0])
    valid = st.sampled_from([bytes(serialize_message(msg)), bytes(serialize_message(state))])
    flipped = st.tuples(valid, st.lists(st.tuples(st.integers(0, 200), st.integers(0, 255)), max_size=4)).map(
        lambda v: bytes(b if i not in dict(v[1]) else dict(v[1])[i] for i, b in enumerate(v[0]))
    )
    cut = st.tuples(valid, st.integers(0, 120)).map(lambda v: v[0][: v[1]])
    return st.one_of(st.binary(max_size=120), flipped, cut, st.tuples(valid, st.binary()).map(lambda v: v[0] + v[1]))


@settings(deadline=None)
@given(data=_mutations())
def test_bytes_that_are_no_message_are_refused_by_name_and_what_is_read_is_rclpys(data):
    for read, kind in ((read_joint_command, JointCommand), (read_joint_state, JointState)):
        try:
            ours = read(data)
        except CdrError:
            ours = None  # refused, with its reason: never another exception
        try:
            theirs = deserialize_message(data, kind)
        except Exception:
            theirs = None
        if ours is not None:  # what it reads, rclpy reads too, the same
            assert theirs is not None, (data.hex(" "), ours)
            assert (ours.sec, ours.nanosec) == (theirs.header.stamp.sec, theirs.header.stamp.nanosec)
            if kind is JointCommand:
                assert (ours.joint_name, ours.tick, ours.reference_id) == (
                    theirs.joint_name,
                    theirs.tick,
                    theirs.reference_id,
                )
                assert np.array_equal([ours.voltage, ours.error], [theirs.voltage, theirs.error], equal_nan=True)
            else:
                assert list(ours.name) == list(theirs.name)
                assert np.array_equal(ours.position, theirs.position, equal_nan=True)


@settings(deadline=None)
@given(names=NAMES, sec=SEC, nanosec=NANOSEC, data=st.data())
def test_controller_state_bytes_are_rclpys_message_and_a_strict_reader_takes_them(names, sec, nanosec, data):
    """~/controller_state's bytes: rclpy reads them as the message built field by field,
    they agree with rclpy's own bytes wherever they write non-zero, and rosbags (a second,
    strict CDR reader, which refuses rclpy's own bytes of it for their slack) reads them."""
    from ament_index_python.packages import get_package_share_directory
    from control_msgs.msg import JointTrajectoryControllerState
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    from trajectory_msgs.msg import JointTrajectoryPoint

    arrays = _arrays(len(names), 7, data.draw)
    ours = ControllerStateCdr(names).encode(sec, nanosec, arrays)
    msg = JointTrajectoryControllerState(joint_names=names, speed_scaling_factor=1.0)
    msg.header.stamp = Time(sec=sec, nanosec=nanosec)
    a = [x.tolist() for x in arrays]
    msg.reference = JointTrajectoryPoint(positions=a[0], velocities=a[1], accelerations=a[2])
    msg.feedback = JointTrajectoryPoint(positions=a[3], velocities=a[4])
    msg.error = JointTrajectoryPoint(positions=a[5], velocities=a[6])
    assert deserialize_message(ours, JointTrajectoryControllerState) == msg
    theirs = serialize_message(msg)
    assert len(ours) <= len(theirs) and all(x == y for x, y in zip(ours, theirs) if x)
    name = "control_msgs/msg/JointTrajectoryControllerState"
    store = get_typestore(Stores.ROS2_JAZZY)
    definition = Path(get_package_share_directory("control_msgs")) / "msg" / "JointTrajectoryControllerState.msg"
    store.register(get_types_from_msg(definition.read_text(), name))  # its fields' types: Jazzy's
    read = store.deserialize_cdr(ours, name)
    assert list(read.joint_names) == names and read.speed_scaling_factor == 1.0
    assert np.array_equal(read.error.velocities, arrays[6]) and (read.header.stamp.sec, read.header.stamp.nanosec) == (
        sec,
        nanosec,
    )


def _outcome(read, data):
    """What a reader makes of ``data``: its fields (NaN equal to NaN), or its refusal."""
    try:
        got = read(data)
    except CdrError as exc:
        return ("refused", str(exc))
    return tuple(np.asarray(v).tobytes() if isinstance(v, np.ndarray | float) else v for v in got)


STATE_NAMES = ["joint_1", "joint_2"]


def _own_shapes():
    """A template's own bytes (random numbers), with bytes flipped, cut short or appended,
    and rclpy's bytes of the same messages."""
    command = st.builds(
        lambda *v: JointCommandCdr("joint_4").encode(*v),
        SEC,
        NANOSEC,
        st.integers(0, 2**64 - 1),
        FLOATS,
        FLOATS,
        FLOATS,
        st.booleans(),
        st.integers(0, 2**32 - 1),
    )
    doubles = st.lists(st.floats(width=64), min_size=2, max_size=2).map(np.array)
    state = st.builds(lambda *v: JointStateCdr(STATE_NAMES).encode(*v), SEC, NANOSEC, doubles, doubles, doubles)
    valid = st.one_of(command, state)
    flipped = valid.flatmap(
        lambda b: st.lists(st.tuples(st.integers(0, len(b) - 1), st.integers(0, 255)), min_size=1, max_size=3).map(
            lambda flips: bytes(dict(flips).get(i, x) for i, x in enumerate(b))
        )
    )
    cut = st.tuples(valid, st.integers(0, 130)).map(lambda v: v[0][: v[1]])
    return st.one_of(
        valid, flipped, cut, st.tuples(valid, st.binary(max_size=9)).map(lambda v: v[0] + v[1]), _mutations()
    )


def _edited(data: bytes, at: int, value: bytes) -> bytes:
    return data[:at] + value + data[at + len(value) :]


_COMMAND = JointCommandCdr("joint_4")
_A_COMMAND = _COMMAND.encode(1, 2, 3, 0.5, 0.25, -1.0, True, 9)
_STATE = JointStateCdr(STATE_NAMES)
_A_STATE = _STATE.encode(1, 2, np.ones(2), np.zeros(2), np.ones(2))


@settings(deadline=None, max_examples=300)
@given(data=_own_shapes())
@example(data=_edited(_A_COMMAND, _COMMAND.brake, b"\x02"))  # a brake byte that is no bool
@example(data=JointCommandCdr("joint_5").encode(1, 2, 3, 0.5, 0.25, -1.0, True, 9))  # another joint, same size
@example(data=_edited(_A_COMMAND, 17, b"\x07"))  # padding as rclpy may leave it
@example(data=_edited(_A_COMMAND, _COMMAND.numbers, np.array(np.nan).tobytes()))  # a NaN voltage
@example(data=JointStateCdr(["joint_1", "joint_3"]).encode(1, 2, np.ones(2), np.zeros(2), np.ones(2)))
@example(data=_edited(_A_STATE, _STATE.velocity - 8, b"\x03"))  # three velocities said, two there
def test_a_template_reads_its_own_shape_as_the_field_reader_does(data):
    """``JointCommandCdr.read`` / ``read_applied`` / ``JointStateCdr.read`` (fixed
    offsets) give what the field-by-field readers give, or refuse as they do, for any bytes."""
    assert _outcome(JointCommandCdr("joint_4").read, data) == _outcome(read_joint_command, data)

    def applied(data: bytes) -> tuple:
        c = read_joint_command(data)
        return c.joint_name, c.sec * 1_000_000_000 + c.nanosec, c.tick, c.voltage

    assert _outcome(JointCommandCdr("joint_4").read_applied, data) == _outcome(applied, data)
    assert _outcome(JointStateCdr(STATE_NAMES).read, data) == _outcome(read_joint_state, data)


def _batch_read(template, msgs: list, fields: dict[str, str]) -> None:
    """``template.columns`` of each message's bytes as the template writes them and as
    rclpy serializes them: each of the template's read, every field as the message holds
    it (``fields``: column -> the message's field); rclpy's read so too, or left to
    another reader (its padding is not zeros)."""
    ours = [m[1] for m in msgs]
    theirs = [serialize_message(m[0]) for m in msgs]
    ok, cols = template.columns(ours + theirs)
    assert ok[: len(msgs)].all()
    rows = np.cumsum(ok) - 1
    for i, (msg, _) in enumerate(msgs * 2):
        if not ok[i]:
            continue
        r = rows[i]
        assert (cols["sec"][r], cols["nanosec"][r]) == (msg.header.stamp.sec, msg.header.stamp.nanosec)
        for column, field in fields.items():
            want = np.asarray(getattr(msg, field))
            assert np.asarray(cols[column][r]).tobytes() == want.astype(cols[column].dtype).tobytes(), column


JOINTS = [f"joint_{i}" for i in range(1, 7)]


@settings(deadline=None, max_examples=50)
@given(sec=st.lists(SEC, min_size=1, max_size=5), data=st.data())
def test_templates_read_many_messages_at_once_as_rclpy_wrote_them(sec, data):
    """The batch readers (``columns``, what a bag's per-tick topics are read with) against
    rclpy's messages of random numbers: /joint_states, ground truth, drive state and a
    joint's command, several stamps at once; a flag byte that is no bool is not read."""
    n = len(JOINTS)
    states, arms, drives, commands = [], [], [], []
    for s in sec:
        nanosec = data.draw(NANOSEC)
        p, v, e, a = _arrays(n, 4, data.draw)
        msg = JointState(name=JOINTS, position=p.tolist(), velocity=v.tolist(), effort=e.tolist())
        msg.header.stamp = Time(sec=s, nanosec=nanosec)
        states.append((msg, JointStateCdr(JOINTS).encode(s, nanosec, p, v, e)))
        tick = data.draw(st.integers(0, 2**64 - 1))
        arm = ArmState(tick=tick, name=JOINTS, position=p.tolist(), velocity=v.tolist(), acceleration=a.tolist())
        arm.effort = e.tolist()
        arm.header.stamp = msg.header.stamp
        arms.append((arm, ArmStateCdr(JOINTS).encode(s, nanosec, tick, p, v, a, e)))
        flags = [np.array(data.draw(st.lists(st.booleans(), min_size=n, max_size=n))) for _ in range(3)]
        floats = _arrays(n, 5, data.draw)
        fields = dict(zip(DriveStateCdr.FLOATS, floats)) | dict(zip(DriveStateCdr.FLAGS, flags))
        drive = DriveState(name=JOINTS, **{f: x.tolist() for f, x in fields.items()})
        drive.header.stamp = msg.header.stamp
        drives.append((drive, DriveStateCdr(JOINTS).encode(s, nanosec, floats, flags)))
        numbers = data.draw(st.lists(FLOATS, min_size=3, max_size=3))
        brake, rid = data.draw(st.booleans()), data.draw(st.integers(0, 2**32 - 1))
        command = JointCommand(joint_name="joint_4", tick=tick, voltage=numbers[0], feedforward=numbers[1])
        command.error, command.brake_active, command.reference_id = numbers[2], brake, rid
        command.header.stamp = msg.header.stamp
        commands.append((command, JointCommandCdr("joint_4").encode(s, nanosec, tick, *numbers, brake, rid)))
    _batch_read(JointStateCdr(JOINTS), states, {"position": "position", "velocity": "velocity", "effort": "effort"})
    _batch_read(ArmStateCdr(JOINTS), arms, {"tick": "tick", **{f: f for f in ArmStateCdr.FIELDS}})
    _batch_read(DriveStateCdr(JOINTS), drives, {f: f for f in (*DriveStateCdr.FLOATS, *DriveStateCdr.FLAGS)})
    names = ("tick", "voltage", "feedforward", "error", "brake_active", "reference_id")
    _batch_read(JointCommandCdr("joint_4"), commands, {f: f for f in names})
    # a flag byte of 2, another joint's command, one cut short: none read
    template = DriveStateCdr(JOINTS)
    bad = bytearray(drives[0][1])
    bad[template.flags[0]] = 2
    cut = commands[0][1][:-1]
    other = JointCommandCdr("joint_5").encode(1, 2, 3, 0.5, 0.25, -1.0, True, 9)
    assert not template.columns([bytes(bad)])[0].any()
    assert not JointCommandCdr("joint_4").columns([cut, other])[0].any()
