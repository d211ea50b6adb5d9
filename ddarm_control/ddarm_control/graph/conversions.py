"""The one place the control messages' fields are named: arrays <-> messages."""

from __future__ import annotations

from array import array

import numpy as np
from trajectory_msgs.msg import JointTrajectory

from ddarm_msgs.msg import FeedforwardTorque, SampledTrajectory

from ..messages.cdr import State
from ..trajectories.reference import Sampled


def _doubles(x: np.ndarray) -> array:
    return array("d", np.ascontiguousarray(x, dtype=float).ravel().tobytes())


def _matrix(values, n: int, name: str) -> np.ndarray:
    arr = np.frombuffer(memoryview(values), dtype=float) if len(values) else np.zeros(0)
    if arr.size != n * 6:
        raise ValueError(f"{name} has {arr.size} values, expected num_samples * 6 = {n * 6}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} has NaN or infinite values")
    return arr.reshape(n, 6).copy()


def sampled_to_msg(s: Sampled, names: list[str], reference_id: int) -> SampledTrajectory:
    msg = SampledTrajectory()
    msg.reference_id = reference_id
    msg.joint_names = names
    msg.start_tick = s.start_tick
    msg.end_tick = s.last_tick
    msg.period = s.period_s
    msg.num_samples = s.num_samples
    msg.position = _doubles(s.position)
    msg.velocity = _doubles(s.velocity)
    msg.acceleration = _doubles(s.acceleration)
    return msg


def msg_to_sampled(msg: SampledTrajectory, names: list[str]) -> Sampled:
    """Raises ValueError (with the reason) on names, lengths or non-finite values."""
    if list(msg.joint_names) != names:
        raise ValueError(f"joint_names {list(msg.joint_names)} != {names}")
    n = msg.num_samples
    if n == 0:
        raise ValueError("empty reference (num_samples = 0)")
    position, velocity, acceleration = (
        _matrix(getattr(msg, name), n, name) for name in ("position", "velocity", "acceleration")
    )
    _check_end(msg)
    return Sampled(msg.start_tick, msg.period, position, velocity, acceleration, msg.end_tick)


def _check_end(msg) -> None:
    if msg.end_tick < msg.start_tick + msg.num_samples - 1:
        raise ValueError(
            f"end_tick {msg.end_tick} before the window's last tick "
            f"{msg.start_tick + msg.num_samples - 1} (start_tick + num_samples - 1)"
        )


def feedforward_to_msg(
    torque: np.ndarray, s: Sampled, names: list[str], reference_id: int, components: str, add_velocity_term: bool
) -> FeedforwardTorque:
    msg = FeedforwardTorque()
    msg.reference_id = reference_id
    msg.joint_names = names
    msg.components = components
    msg.add_velocity_term = add_velocity_term
    msg.start_tick = s.start_tick
    msg.end_tick = s.last_tick
    msg.num_samples = s.num_samples
    msg.torque = _doubles(torque)
    return msg


def msg_to_feedforward(msg: FeedforwardTorque, names: list[str]) -> np.ndarray:
    if list(msg.joint_names) != names:
        raise ValueError(f"joint_names {list(msg.joint_names)} != {names}")
    torque = _matrix(msg.torque, msg.num_samples, "torque")
    _check_end(msg)
    return torque


def joint_trajectory_points(msg: JointTrajectory) -> tuple[list[str], list[float], list[dict]]:
    """(names, times, points) of a trajectory_msgs/JointTrajectory, unvalidated."""
    times = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points]
    points = [
        {"positions": list(p.positions), "velocities": list(p.velocities), "accelerations": list(p.accelerations)}
        for p in msg.points
    ]
    return list(msg.joint_names), times, points


#: the parts of an action's or a service's type name (``Fjt_SendGoal_Request``) and where
#: rosidl's Python puts each (``Fjt.Impl.SendGoalService.Request``)
_INTERFACE_PARTS = {
    "Goal": ("Goal",),
    "Result": ("Result",),
    "Feedback": ("Feedback",),
    "FeedbackMessage": ("Impl", "FeedbackMessage"),
    "SendGoal_Request": ("Impl", "SendGoalService", "Request"),
    "SendGoal_Response": ("Impl", "SendGoalService", "Response"),
    "SendGoal_Event": ("Impl", "SendGoalService", "Event"),
    "GetResult_Request": ("Impl", "GetResultService", "Request"),
    "GetResult_Response": ("Impl", "GetResultService", "Response"),
    "GetResult_Event": ("Impl", "GetResultService", "Event"),
    "Request": ("Request",),
    "Response": ("Response",),
    "Event": ("Event",),
}


def get_message(type_name: str):
    """The Python class of ``pkg/msg/Type``, and of the messages inside an action or a
    service (``pkg/action/Name_FeedbackMessage``, ``pkg/srv/Name_Request``: the types of
    an action's topics); rosidl_runtime_py, which does this, is not on PyPI."""
    import importlib

    pkg, kind, name = type_name.split("/")
    module = importlib.import_module(f"{pkg}.{kind}")
    if kind == "msg" or hasattr(module, name):
        return getattr(module, name)
    for suffix, path in _INTERFACE_PARTS.items():
        if name.endswith("_" + suffix):
            obj = getattr(module, name[: -len(suffix) - 1])
            for attr in path:
                obj = getattr(obj, attr)
            return obj
    raise AttributeError(f"no message type {type_name}")


def state_of(msg) -> State:
    """A sensor_msgs/JointState object's fields, as messages/cdr.py reads them from bytes."""
    stamp = msg.header.stamp
    return State(stamp.sec, stamp.nanosec, tuple(msg.name), msg.position, msg.velocity, msg.effort)
