"""The paper's control laws, ROS-free: the servo (Fig. 3), its gains (5.1-5.2), the
speed-limit brake (5.3), the lag compensator (7.1), the computed-torque feedforward
(eq. 18) and the references. The nodes (``ddarm_control.nodes``) are not part of it."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ddarm_description.lazy import lazy_exports

_EXPORTS = {
    "ServoLaw": "ddarm_control.servo",
    "ServoConfig": "ddarm_control.servo",
    "ServoState": "ddarm_control.servo",
    "ServoOutput": "ddarm_control.servo",
    "design_gains": "ddarm_control.gains",
    "JointGains": "ddarm_control.gains",
    "Feedforward": "ddarm_control.feedforward",
    "Components": "ddarm_control.feedforward",
    "servo_config": "ddarm_control.controller",
    "ControllerSpec": "ddarm_control.controller",
    "JointControl": "ddarm_control.controller",
    "SpeedLimit": "ddarm_control.speed_limit",
    "LagCompensator": "ddarm_control.lag_compensator",
    "Reference": "ddarm_control.trajectories.reference",
    "Sampled": "ddarm_control.trajectories.reference",
    "ReferenceSpec": "ddarm_control.trajectories.reference",
    "SegmentSpec": "ddarm_control.trajectories.reference",
    "validate_points": "ddarm_control.trajectories.validation",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

if TYPE_CHECKING:
    from .controller import ControllerSpec, JointControl, servo_config
    from .feedforward import Components, Feedforward
    from .gains import JointGains, design_gains
    from .lag_compensator import LagCompensator
    from .servo import ServoConfig, ServoLaw, ServoOutput, ServoState
    from .speed_limit import SpeedLimit
    from .trajectories.reference import Reference, ReferenceSpec, Sampled, SegmentSpec
    from .trajectories.validation import validate_points
