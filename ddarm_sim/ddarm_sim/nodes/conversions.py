"""The one place the plant's message fields are named: Measurement <-> messages."""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from ddarm_control.graph.cdr import ArmStateCdr, CdrError, ClockCdr, DriveStateCdr, JointStateCdr, read_joint_command
from ddarm_control.ticks import stamp_ns
from ddarm_msgs.msg import ArmState, DriveState
from ddarm_msgs.msg import Disturbance as DisturbanceMsg
from ddarm_sim.plant.config import Measurement
from ddarm_sim.plant.disturbance import Disturbance


def stamp(tick: int, period_ns: int) -> Time:
    """Simulated time t_k = k * period, exactly, as builtin_interfaces/Time."""
    ns = tick * period_ns
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


stamp_to_ns = stamp_ns  # ddarm_control.ticks: the one decoding of a stamp


def joint_state(m: Measurement, names: list[str], t: Time) -> JointState:
    """/joint_states: the encoder readings; effort = motor torque applied."""
    msg = JointState()
    msg.header.stamp = t
    msg.name = names
    msg.position = m.position.tolist()
    msg.velocity = m.velocity.tolist()
    msg.effort = m.torque.tolist()
    return msg


def ground_truth(m: Measurement, names: list[str], t: Time) -> ArmState:
    msg = ArmState()
    msg.header.stamp = t
    msg.tick = m.tick
    msg.name = names
    msg.position = m.true_position.tolist()
    msg.velocity = m.true_velocity.tolist()
    msg.acceleration = m.true_acceleration.tolist()
    msg.effort = m.torque.tolist()
    return msg


def drive_state(m: Measurement, names: list[str], t: Time) -> DriveState:
    msg = DriveState()
    msg.header.stamp = t
    msg.name = names
    msg.voltage = m.voltage.tolist()
    msg.torque = m.torque.tolist()
    msg.current = m.current.tolist()
    msg.back_emf = m.back_emf.tolist()
    msg.friction = m.friction.tolist()
    msg.saturated = m.saturated.tolist()
    msg.at_limit = m.at_limit.tolist()
    msg.faulted = m.faulted.tolist()
    return msg


def clock(t: Time) -> Clock:
    return Clock(clock=t)


class TickMessages:
    """The plant's per-tick messages of a measurement: as CDR bytes built from its arrays
    (``cdr``: what goes through DDS; graph/cdr.py), or as message objects (a container's
    subscribers in the process take the object itself). The same fields either way."""

    def __init__(self, names: list[str], period_ns: int, cdr: bool) -> None:
        self.names, self.period_ns, self.cdr = names, period_ns, cdr
        self.js, self.truth, self.drive, self.clk = (
            JointStateCdr(names),
            ArmStateCdr(names),
            DriveStateCdr(names),
            ClockCdr(),
        )

    def joint_state(self, m: Measurement) -> JointState | bytes:
        if not self.cdr:
            return joint_state(m, self.names, stamp(m.tick, self.period_ns))
        return self.js.encode(*self._sec_ns(m), m.position, m.velocity, m.torque)

    def clock(self, m: Measurement) -> Clock | bytes:
        return self.clk.encode(*self._sec_ns(m)) if self.cdr else clock(stamp(m.tick, self.period_ns))

    def ground_truth(self, m: Measurement) -> ArmState | bytes:
        if not self.cdr:
            return ground_truth(m, self.names, stamp(m.tick, self.period_ns))
        return self.truth.encode(
            *self._sec_ns(m), m.tick, m.true_position, m.true_velocity, m.true_acceleration, m.torque
        )

    def drive_state(self, m: Measurement) -> DriveState | bytes:
        if not self.cdr:
            return drive_state(m, self.names, stamp(m.tick, self.period_ns))
        return self.drive.encode(
            *self._sec_ns(m),
            (m.voltage, m.torque, m.current, m.back_emf, m.friction),
            (m.saturated, m.at_limit, m.faulted),
        )

    def _sec_ns(self, m: Measurement) -> tuple[int, int]:
        return divmod(m.tick * self.period_ns, 1_000_000_000)


def command_callback(cdr: bool, index: int, topic: str, on_command, refuse):
    """The callback of joint ``index``'s command subscription (on ``topic``), which calls
    ``on_command(index, joint_name, stamp_ns, tick, voltage)``: from the raw CDR bytes read
    here (``cdr``: through DDS, a JointCommand object is never built; bytes that are no
    JointCommand are refused, ``refuse("malformed", why)``), or from the message's fields."""
    if not cdr:
        return lambda msg: on_command(index, msg.joint_name, stamp_ns(msg.header.stamp), msg.tick, msg.voltage)

    def take(data: bytes) -> None:
        try:
            c = read_joint_command(data)
        except CdrError as exc:
            refuse("malformed", f"{topic}: {len(data)} bytes that are no JointCommand: {exc}")
            return
        on_command(index, c.joint_name, stamp_ns(c), c.tick, c.voltage)

    return take


def disturbance_from_msg(msg: DisturbanceMsg, n_joints: int = 6) -> Disturbance:
    """Raises ValueError (with the reason) on non-finite values or a wrong length."""
    torque = list(msg.joint_torque) or [0.0] * n_joints
    if len(torque) != n_joints:
        raise ValueError(f"joint_torque has {len(torque)} values, expected 0 or {n_joints}")
    values = np.array([*msg.point, *msg.force, *torque], dtype=float)
    if not np.all(np.isfinite(values)):
        raise ValueError("disturbance has NaN or infinite values")
    return Disturbance(
        frame=msg.frame, point_m=tuple(msg.point), force_n=tuple(msg.force), joint_torque_nm=tuple(torque)
    )
