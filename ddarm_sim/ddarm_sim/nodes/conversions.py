"""The one place the plant's message fields are named: Measurement <-> messages."""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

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
