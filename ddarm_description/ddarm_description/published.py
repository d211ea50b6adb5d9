"""What the paper publishes as results, in the data file's ``identification`` and
``results`` sections: the numbers DDArm's experiments are compared with (never inputs of
the model)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Identification:
    joints: tuple[str, ...]
    open_loop_time_constant_s: tuple[float, ...]
    max_velocity_gain_printed: tuple[float, ...]
    feedback_time_constant_s: tuple[float, ...]
    joint_1_theta_2_deg: tuple[float, ...]
    table_4_theta_2_deg: float


@dataclass(frozen=True)
class JointValues:
    joints: tuple[str, ...]
    values: tuple[float, ...]


@dataclass(frozen=True)
class Repeatability:
    joint_1_offset_uncompensated: float
    joint_1_offset_compensated: float
    joint_1_sd_compensated: float
    joint_4_sd: float
    joint_6_sd: float


@dataclass(frozen=True)
class ServoStiffness:
    joints: tuple[str, ...]
    link_length_m: tuple[float, ...]
    ks_uncompensated_n_per_mm: tuple[float, ...]
    ks_compensated_n_per_mm: tuple[float, ...]


@dataclass(frozen=True)
class Results:
    damping_factor_range: tuple[float, float]
    step_delay_time_s: JointValues
    repeatability_deg: Repeatability
    lag_compensator_low_frequency_gain: float
    servo_stiffness: ServoStiffness
