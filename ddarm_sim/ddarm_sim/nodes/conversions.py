"""The one place the plant's message fields are named: Measurement <-> messages."""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time

from ddarm_control.messages.cdr import ArmStateCdr, CdrError, ClockCdr, DriveStateCdr, JointCommandCdr, JointStateCdr
from ddarm_control.ticks import stamp_ns
from ddarm_msgs.msg import Disturbance as DisturbanceMsg
from ddarm_sim.plant.config import Measurement
from ddarm_sim.plant.disturbance import Disturbance


def stamp(tick: int, period_ns: int) -> Time:
    """Simulated time t_k = k * period, exactly, as builtin_interfaces/Time."""
    ns = tick * period_ns
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


stamp_to_ns = stamp_ns  # ddarm_control.ticks: the one decoding of a stamp


class TickMessages:
    """The plant's per-tick messages of a measurement as CDR bytes built from its arrays
    (messages/cdr.py: no message object is built; the recorder writes these bytes, in a
    container too). The fields: /joint_states the encoder readings with effort the motor
    torque applied; ground truth the true state; drive state the drives' signals and flags."""

    def __init__(self, names: list[str], period_ns: int) -> None:
        self.names, self.period_ns = names, period_ns
        self.js, self.truth, self.drive, self.clk = (
            JointStateCdr(names),
            ArmStateCdr(names),
            DriveStateCdr(names),
            ClockCdr(),
        )
        self._tick, self._stamp = -1, (0, 0)

    def joint_state(self, m: Measurement) -> bytes:
        return self.js.encode(*self._sec_ns(m), m.position, m.velocity, m.torque)

    def clock(self, m: Measurement) -> bytes:
        return self.clk.encode(*self._sec_ns(m))

    def ground_truth(self, m: Measurement) -> bytes:
        return self.truth.encode(
            *self._sec_ns(m), m.tick, m.true_position, m.true_velocity, m.true_acceleration, m.torque
        )

    def drive_state(self, m: Measurement) -> bytes:
        return self.drive.encode(
            *self._sec_ns(m),
            (m.voltage, m.torque, m.current, m.back_emf, m.friction),
            (m.saturated, m.at_limit, m.faulted),
        )

    def _sec_ns(self, m: Measurement) -> tuple[int, int]:
        """The stamp of ``m``'s tick (once a tick for its four messages)."""
        if m.tick != self._tick:
            self._tick, self._stamp = m.tick, divmod(m.tick * self.period_ns, 1_000_000_000)
        return self._stamp


def command_callback(index: int, joint_name: str, topic: str, on_command, refuse):
    """The callback of joint ``index``'s command subscription (on ``topic``), which calls
    ``on_command(index, joint_name, stamp_ns, tick, voltage, received_ns)`` (when DDS
    received it, if taken with its info; else None) for a command given as its
    CDR bytes (read here: no JointCommand object is built; a command of the joint's own
    shape, as DDArm's servos write it, at fixed offsets: ``JointCommandCdr.read_applied``; bytes
    that are no JointCommand are refused, ``refuse("malformed", why)``) or as the object
    (a controller node's in a container, an external controller's from DDS there)."""
    reader = JointCommandCdr(joint_name)

    def take(data, info: dict | None = None) -> None:
        received = info.get("received_timestamp") if info else None
        if not isinstance(data, bytes):
            on_command(index, data.joint_name, stamp_ns(data.header.stamp), data.tick, data.voltage, received)
            return
        try:
            joint, ns, tick, voltage = reader.read_applied(data)
        except CdrError as exc:
            refuse("malformed", f"{topic}: {len(data)} bytes that are no JointCommand: {exc}")
            return
        on_command(index, joint, ns, tick, voltage, received)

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
