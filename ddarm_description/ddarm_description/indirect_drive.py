"""Section 4's comparison plant: the same arm behind gears (eqs. 13-17).

``indirect_drive_arm(params)`` returns the arm's data with every joint geared at the
data file's ratio r (``indirect_drive``): torque gain r K*, back-EMF damping r^2 C
(eq. 15), peak torque r tau_max, transmission inertia J_T chosen by eq. (17) so that
r^2 J_T = J_L(theta_typical) (the link inertia M_ii at the typical configuration), and
transmission friction f_T. Everything downstream (Plant, gain design, feedforward)
reads the returned ArmParams as it reads the direct-drive one, so both arms run
"under the same control design".
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .model import Arm, joint_inertias
from .params import ArmParams, load_arm_params


def link_inertia(params: ArmParams, q: np.ndarray) -> np.ndarray:
    """J_L(theta): the diagonal of the links' mass matrix, without any transmission."""
    return joint_inertias(direct_drive_arm(params), q)


def direct_drive_arm(params: ArmParams) -> ArmParams:
    """The arm with every transmission removed (r = 1): the data file's arm."""
    return _with_actuators(
        params,
        [
            dataclasses.replace(
                j.actuator, gear_ratio=1.0, transmission_inertia_kg_m2=0.0, transmission_friction_nm=0.0
            )
            for j in params.joints
        ],
    )


def indirect_drive_arm(params: ArmParams, gear_ratio: float | None = None) -> ArmParams:
    """The geared comparison arm of section 4 (ratio from the data file unless given)."""
    spec = params.indirect_drive
    r = float(spec.gear_ratio if gear_ratio is None else gear_ratio)
    if not r >= 1.0:
        raise ValueError(f"gear ratio must be >= 1, got {r}")
    j_l = link_inertia(params, np.radians(spec.typical_configuration_deg))
    actuators = []
    for i, joint in enumerate(params.joints):
        act = joint.actuator
        actuators.append(
            dataclasses.replace(
                act,
                gear_ratio=r,
                transmission_inertia_kg_m2=float(j_l[i]) / r**2,  # eq. (17)
                transmission_friction_nm=spec.transmission_friction_fraction_of_peak * r * act.peak_torque_nm,
            )
        )
    return _with_actuators(params, actuators)


def _with_actuators(params: ArmParams, actuators: list) -> ArmParams:
    joints = tuple(dataclasses.replace(j, actuator=a) for j, a in zip(params.joints, actuators))
    return dataclasses.replace(params, joints=joints)


#: the arms a scenario or node can run (parameter / scenario key ``arm``)
ARMS = ("direct_drive", "indirect_drive")


def select_arm(name: str, params: ArmParams) -> ArmParams:
    """``params`` as given for "direct_drive" (the data file's arm), geared for "indirect_drive"."""
    if name == "direct_drive":
        return params
    if name == "indirect_drive":
        return indirect_drive_arm(params)
    raise ValueError(f"unknown arm {name!r}; known: {ARMS}")


def load_arm(name: str = "direct_drive", payload_kg: float = 0.0) -> Arm:
    """The process's Arm of one of ``ARMS`` built from the installed data file."""
    return Arm.of(select_arm(name, load_arm_params()), payload_kg)
