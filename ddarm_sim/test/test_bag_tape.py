"""A bag's tape (analysis/bag_tape.py: per-tick topics read as columns) against a second
formulation: every message decoded by mcap_ros2 one at a time and looked up tick by tick,
as the docstring of ``bag_to_tape`` says a tape is made. Random bags: the graph's own
bytes and rclpy's for the same messages, re-sent and missing ticks, bytes that are no
message, several references and the commands that switch between them."""

from __future__ import annotations

import tempfile
import warnings
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from ddarm_control.messages.cdr import ArmStateCdr, DriveStateCdr, JointCommandCdr, JointStateCdr
from ddarm_msgs.msg import ArmState, DriveState, JointCommand, SampledTrajectory
from ddarm_sim.analysis.bag_tape import bag_to_tape
from ddarm_sim.analysis.tape import FIELDS, TapeBuilder
from ddarm_sim.recording.bag import BagFile, read_messages
from ddarm_sim.recording.schemas import qos_dict, qos_profiles_yaml
from ddarm_sim.recording.writer import BagWriter

NAMES = [f"joint_{i}" for i in range(1, 7)]
PERIOD_NS = 1_000_000
TYPES = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/ddarm/ground_truth": "ddarm_msgs/msg/ArmState",
    "/ddarm/drive_state": "ddarm_msgs/msg/DriveState",
    "/ddarm/reference": "ddarm_msgs/msg/SampledTrajectory",
    **{f"/ddarm/{j}/command": "ddarm_msgs/msg/JointCommand" for j in NAMES},
}


def tape_by_messages(bag: Path, end_ns=None, start_ns=None):
    """The second formulation: each message decoded, then each tick looked up."""
    rows: dict[str, dict[int, object]] = {}
    windows: dict[int, list] = {}
    servo: dict[tuple[int, int], object] = {}
    first_id = period = first_tick = None
    used = {t for t in BagFile(bag).topics() if t in TYPES}
    for topic, log_ns, msg in read_messages(bag, used, end_ns):
        if topic == "/ddarm/reference":
            if period is None:
                period = round(msg.period * 1e9)
                first_tick = 0 if start_ns is None else -(-start_ns // period)
                first_id = msg.reference_id
            w = windows.setdefault(msg.reference_id, [])
            if w and w[-1][0] <= first_tick and msg.start_tick <= first_tick:
                w.pop()
            w.append((msg.start_tick, np.reshape(msg.position, (-1, 6)), np.reshape(msg.velocity, (-1, 6))))
        elif start_ns is not None and log_ns < start_ns:
            continue
        elif topic.endswith("/command"):
            servo[(NAMES.index(msg.joint_name), msg.tick)] = msg
        elif len(msg.position if hasattr(msg, "position") else msg.voltage) == 6:
            rows.setdefault(topic, {})[msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec] = msg
    ticks = [t // period for t in rows["/joint_states"] if t // period >= first_tick]
    n = max(ticks) + 1 - first_tick
    tb = TapeBuilder(n)
    following = [first_id] * 6
    for k in range(first_tick, first_tick + n):
        t = k * period
        ref = np.zeros((2, 6))
        for j in range(6):
            st_ = servo.get((j, k))
            if st_ is not None and st_.reference_id in windows:
                following[j] = st_.reference_id
            w = windows[following[j]]
            start, pos, vel = w[max(sum(s <= k for s, _, _ in w) - 1, 0)]
            row = min(max(k - start, 0), pos.shape[0] - 1)
            ref[:, j] = pos[row, j], vel[row, j]
        values = dict(time_s=t * 1e-9, reference_position=ref[0], reference_velocity=ref[1])
        js, gt = rows["/joint_states"].get(t), rows.get("/ddarm/ground_truth", {}).get(t)
        nxt = rows.get("/ddarm/drive_state", {}).get(t + period)
        if js is not None:
            values.update(position=js.position, velocity=js.velocity)
        if gt is not None:
            values.update(true_position=gt.position, true_velocity=gt.velocity)
        if nxt is not None:
            values.update(voltage=nxt.voltage, torque=nxt.torque)
        commands = [servo.get((j, k)) for j in range(6)]
        values.update(
            feedforward=[np.nan if c is None else c.feedforward for c in commands],
            brake=[0.0 if c is None else float(c.brake_active) for c in commands],
            saturated=np.zeros(6) if nxt is None else np.array(nxt.saturated, float),
        )
        tb.row(k - first_tick, **values)
    tape = tb.build()
    for name, src in (("true_position", tape.position), ("true_velocity", tape.velocity)):
        arr = getattr(tape, name)
        arr[np.isnan(arr)] = src[np.isnan(arr)]
    return tape


@st.composite
def bags(draw):
    """A bag's messages in order: (topic, bytes, log time). Hypothesis draws the bag's
    shape (its length and seed); a generator of that seed, its numbers and each tick's
    choices (how each message is written, or not)."""
    n = draw(st.integers(3, 30))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    six = lambda: rng.uniform(-10, 10, 6)  # noqa: E731
    out = []
    switch = rng.integers(0, n + 1, 6)  # the tick each servo takes reference 2 from

    def reference(rid: int, start: int) -> None:
        msg = SampledTrajectory(reference_id=rid, joint_names=NAMES, start_tick=start, period=PERIOD_NS * 1e-9)
        rows = int(rng.integers(1, n + 3))
        msg.position, msg.velocity = rng.uniform(-10, 10, 6 * rows).tolist(), rng.uniform(-10, 10, 6 * rows).tolist()
        out.append(("/ddarm/reference", serialize_message(msg), start * PERIOD_NS))

    reference(1, 0)
    for k in range(n + 1):
        if k == n // 2:
            reference(2, k)  # a second reference; and another window of the first
            reference(1, k)
        sec, nanosec = divmod(k * PERIOD_NS, 10**9)
        p, v, a, e = six(), six(), six(), six()
        floats5 = [six() for _ in range(5)]
        flags = [rng.integers(0, 2, 6).astype(bool) for _ in range(3)]
        js = JointState(name=NAMES, position=p.tolist(), velocity=v.tolist(), effort=e.tolist())
        gt = ArmState(tick=k, name=NAMES, position=p.tolist(), velocity=v.tolist(), acceleration=a.tolist())
        gt.effort = e.tolist()
        fields = dict(zip(DriveStateCdr.FLOATS, floats5)) | dict(zip(DriveStateCdr.FLAGS, flags))
        dr = DriveState(name=NAMES, **{f: np.asarray(x).tolist() for f, x in fields.items()})
        for m in (js, gt, dr):
            m.header.stamp.sec, m.header.stamp.nanosec = sec, nanosec
        ours = {
            "/joint_states": JointStateCdr(NAMES).encode(sec, nanosec, p, v, e),
            "/ddarm/ground_truth": ArmStateCdr(NAMES).encode(sec, nanosec, k, p, v, a, e),
            "/ddarm/drive_state": DriveStateCdr(NAMES).encode(sec, nanosec, floats5, flags),
        }
        theirs = dict(zip(ours, (js, gt, dr)))
        for topic in ours:
            how = rng.choice(["ours", "ours", "rclpy", "missing", "twice", "junk"])
            if how == "missing" and (topic != "/joint_states" or 0 < k < n):  # (a state first and last)
                continue
            data = serialize_message(theirs[topic]) if how == "rclpy" else ours[topic]
            out.append((topic, data, k * PERIOD_NS))
            if how == "twice":  # again, other numbers where they are a state's: the later one counts
                other = JointStateCdr(NAMES).encode(sec, nanosec, six(), v, e)
                out.append((topic, other if topic == "/joint_states" else data, k * PERIOD_NS))
            if how == "junk":
                out.append((topic, rng.bytes(int(rng.integers(0, 41))), k * PERIOD_NS))
        for j, joint in enumerate(NAMES):
            if rng.integers(0, 6) == 0:
                continue  # no command for this tick
            rid = int(rng.choice([7, 2, 2])) if k >= switch[j] else 1
            ff, brake = float(rng.uniform(-10, 10)), bool(rng.integers(0, 2))
            c = JointCommand(joint_name=joint, tick=k, voltage=1.0, feedforward=ff, brake_active=brake)
            c.reference_id = rid
            c.header.stamp.sec, c.header.stamp.nanosec = sec, nanosec
            data = (
                serialize_message(c)
                if rng.integers(0, 2)
                else JointCommandCdr(joint).encode(sec, nanosec, k, 1.0, ff, 0.0, brake, rid)
            )
            out.append((f"/ddarm/{joint}/command", data, k * PERIOD_NS))
    return n, out


@settings(deadline=None, max_examples=40)
@given(bag=bags(), window=st.tuples(st.integers(0, 30), st.integers(0, 40)))
def test_a_bag_s_tape_is_each_message_decoded_and_looked_up_tick_by_tick(bag, window):
    n, messages = bag
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bag"
        with BagWriter(path) as writer:
            qos = qos_profiles_yaml([qos_dict("reliable", "volatile")])
            for topic, type_name in TYPES.items():
                writer.add_topic(topic, type_name, qos, "")
            for topic, data, log_ns in messages:
                writer.write(topic, data, log_ns)
        start, length = window
        ranges = [(None, None), (start * PERIOD_NS, None), (None, (start + length + 1) * PERIOD_NS)]
        for start_ns, end_ns in ranges:
            if start_ns is not None and start_ns > n * PERIOD_NS:
                continue
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the junk, said by both
                got = bag_to_tape(path, end_ns=end_ns, start_ns=start_ns)
                want = tape_by_messages(path, end_ns=end_ns, start_ns=start_ns)
            for name in FIELDS:
                np.testing.assert_array_equal(getattr(got, name), getattr(want, name), err_msg=name)
