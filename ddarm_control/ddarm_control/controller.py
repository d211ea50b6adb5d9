"""Assemble a joint's servo from the data file and a controller spec (ROS-free).

The servo node and ``ddarm simulate`` both build a joint's ``JointServoChoice`` from the
scenario (the node through its parameters: strict_yaml.to_parameters, from_parameters)
and call ``servo_config`` with it, so the graph and the in-process run compute with the
same numbers.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ddarm_description.params import ArmParams
from ddarm_description.strict_yaml import parameter_doc

from .gains import DEFAULT_DAMPING_FACTOR, design_gains
from .lag_compensator import LagCompensator, position_loop_crossover
from .servo import ServoConfig
from .speed_limit import design_speed_limit, no_brake


@dataclass(frozen=True)
class JointControl:
    """Per-joint choices; None means: designed from the model."""

    kp_v_per_rad: float | None = None
    kv_v_s_per_rad: float | None = None
    brake: bool = True
    lag_compensator: bool = False
    #: this joint's damping factor for Kp (None: the controller's damping_factor)
    damping_factor: float | None = None

    def __post_init__(self) -> None:
        if self.damping_factor is not None and not 0.1 <= self.damping_factor <= 10.0:
            raise ValueError(f"damping_factor {self.damping_factor} outside [0.1, 10]")


@dataclass(frozen=True)
class ControllerSpec:
    damping_factor: float = DEFAULT_DAMPING_FACTOR
    #: configuration the gains are designed at (deg); None: the run's initial one
    design_configuration_deg: tuple[float, ...] | None = None
    joints: dict[str, JointControl] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not 0.1 <= self.damping_factor <= 10.0:
            raise ValueError(f"damping_factor {self.damping_factor} outside [0.1, 10]")

    def damping_for(self, joint: str) -> float:
        """The joint's own damping factor, else the controller's."""
        own = self.joints.get(joint, JointControl()).damping_factor
        return self.damping_factor if own is None else own


@dataclass(frozen=True)
class JointServoChoice:
    """What one joint's servo is built from besides the data file: the servo node's
    parameters of the same names (ddarm_control/graph/node_parameters.py declares them
    from here)."""

    damping_factor: float = field(
        default=DEFAULT_DAMPING_FACTOR, metadata=parameter_doc("zeta for the position gain (5.2)", "", 0.1, 10.0)
    )
    kp: float | None = field(
        default=None, metadata=parameter_doc("position gain (not set: designed from zeta)", "V/rad", 0, 1e5)
    )
    kv: float | None = field(
        default=None, metadata=parameter_doc("velocity gain (not set: designed from Table 4)", "V s/rad", 0, 1e4)
    )
    brake: bool = field(default=True, metadata=parameter_doc("speed-limit brake (5.3)"))
    lag_compensator: bool = field(default=False, metadata=parameter_doc("phase-lag compensator (7.1)"))
    design_configuration: tuple[float, ...] = field(
        default=(0.0,) * 6, metadata=parameter_doc("configuration the gains are designed at", "rad")
    )
    model_payload_kg: float = field(
        default=0.0, metadata=parameter_doc("payload in the controller's model", "kg", 0, 6)
    )

    @classmethod
    def of(cls, spec: ControllerSpec, joint: str, q_design: np.ndarray, payload_kg: float = 0.0) -> JointServoChoice:
        """The choice a controller spec makes for ``joint``, designed at ``q_design`` (rad)."""
        c = spec.joints.get(joint, JointControl())
        q = tuple(float(x) for x in q_design)
        return cls(spec.damping_for(joint), c.kp_v_per_rad, c.kv_v_s_per_rad, c.brake, c.lag_compensator, q, payload_kg)

    def config(self, params: ArmParams, joint: str) -> ServoConfig:
        """The joint's servo (``servo_config``) as this choice makes it."""
        control = JointControl(self.kp, self.kv, self.brake, self.lag_compensator)
        spec = ControllerSpec(self.damping_factor, None, {joint: control})
        return servo_config(params, spec, joint, np.array(self.design_configuration), self.model_payload_kg)


def servo_config(
    params: ArmParams, spec: ControllerSpec, joint: str, q_design: np.ndarray, payload_kg: float = 0.0
) -> ServoConfig:
    i = params.index(joint)
    choice = spec.joints.get(joint, JointControl())
    gains = design_gains(params, q_design, spec.damping_for(joint), payload_kg)[i]
    kp = gains.kp_v_per_rad if choice.kp_v_per_rad is None else choice.kp_v_per_rad
    kv = gains.kv_v_s_per_rad if choice.kv_v_s_per_rad is None else choice.kv_v_s_per_rad
    u_max = float(params.input_limit[i])
    servo = params.servo  # the circuit's assumed ranges (data file)
    u_pos = servo.position_signal_range_in_input_ranges * u_max
    # the brake is a velocity-feedback gain (5.3): none without velocity feedback
    speed = (
        design_speed_limit(
            kv,
            float(params.speed_limit[i]),
            u_max,
            u_pos,
            servo.brake_knee_fraction_of_speed_limit,
            servo.brake_full_fraction_of_speed_limit,
            servo.brake_lookahead_periods,
            float(params.velocity_quantum[i]),
        )
        if choice.brake and kv > 0
        else no_brake(kv)
    )
    config = ServoConfig(
        joint, float(kp), float(kv), float(params.kstar[i]), float(params.back_emf_damping[i]), u_max, u_pos, speed
    )
    if not choice.lag_compensator:
        return config
    crossover = position_loop_crossover(gains.inertia_kg_m2, config.kv_star, config.kp_star)
    return replace(
        config,
        lag=LagCompensator(
            servo.lag_zero_fraction_of_crossover * crossover, params.results.lag_compensator_low_frequency_gain
        ),
    )
