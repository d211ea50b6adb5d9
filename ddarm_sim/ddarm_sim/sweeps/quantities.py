"""The sweep axes by name (``quantity:`` in a spec): the quantities a control researcher
varies first, each the scenario or data-file keys it stands for, so a spec says
``quantity: inertia_scale, joint: joint_4`` rather than the six link keys it sets.

Each quantity turns one axis value into ``--set`` lines (``KEY=VALUE``, or ``KEY*=FACTOR``
for a factor of the data file's value there), with the prefixes of spec.py: ``data.`` the
whole arm's file (the plant and every controller), ``plant_data.`` the plant's only (the
controllers keep the file's values: an identification's error). The table in
sweeps/README.md lists them; a test holds the two equal.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass

from ddarm_description.params import ArmParams, load_arm_params


@dataclass(frozen=True)
class Quantity:
    """What an axis of this name varies (sweeps/README.md's table: its values' meaning and unit)."""

    #: (value, joint index or None, the data file's arm) -> the axis's --set lines
    sets: Callable[[float, int | None, ArmParams], list[str]]
    #: "required", "optional" (no joint: every joint, or the controller's default) or "none"
    joint: str = "none"


def _inertia(factor: float, j: int | None, arm: ArmParams) -> list[str]:
    # the links joint j moves: its own and every one beyond it (Table 4's inertia is theirs)
    return [
        f"plant_data.joints[{k}].link.{name}*={json.dumps(factor)}"
        for k in range(j or 0, len(arm.joint_names))
        for name in ("mass_kg", "inertia_kg_m2")
    ]


def _damping(value: float, j: int | None, arm: ArmParams) -> list[str]:
    where = "controller.damping_factor" if j is None else f"controller.joints.{arm.joint_names[j]}.damping_factor"
    return [f"{where}={json.dumps(value)}"]


def _encoder_bits(bits: float, j: int | None, arm: ArmParams) -> list[str]:
    if bits != int(bits):
        raise ValueError(f"quantity encoder_bits: a whole number of bits, got {bits!r}")
    joints = range(len(arm.joint_names)) if j is None else [j]
    return [f"data.joints[{k}].encoder_bits={int(bits)}" for k in joints]


def _torque_noise(fraction: float, j: int | None, arm: ArmParams) -> list[str]:
    # as the repeatability trials draw it: a fraction of each joint's peak torque (sd)
    sds = [fraction * float(t) for t in arm.peak_torque]
    return [f"plant.torque_noise_sd_nm={json.dumps(sds)}"]


def _key(key: str, scale: bool = False) -> Callable[[float, int | None, ArmParams], list[str]]:
    return lambda value, j, arm: [f"{key}{'*' if scale else ''}={json.dumps(value)}"]


QUANTITIES: dict[str, Quantity] = {
    "inertia_scale": Quantity(_inertia, "required"),  # the plant's moved links over the identified (factor)
    "payload_kg": Quantity(_key("plant.payload_kg")),
    "feedforward_payload_kg": Quantity(_key("feedforward.payload_kg")),
    "damping_factor": Quantity(_damping, "optional"),
    "coulomb_friction_scale": Quantity(_key("data.friction.coulomb_fraction_of_peak_torque", scale=True)),
    "viscous_friction_scale": Quantity(_key("data.friction.viscous_fraction_of_c", scale=True)),
    "encoder_bits": Quantity(_encoder_bits, "optional"),
    "velocity_levels": Quantity(_key("data.velocity_measurement.levels_per_full_scale")),
    "torque_noise_fraction": Quantity(_torque_noise),  # sd over each joint's peak torque
    "lag_gain": Quantity(_key("data.results.lag_compensator_low_frequency_gain")),
    "lag_zero_fraction": Quantity(_key("data.servo.lag_zero_fraction_of_crossover")),
}


def quantity_sets(name: str, joint: str, value: float) -> list[str]:
    """The --set lines of quantity ``name`` (of ``joint``, "" for none) at ``value``;
    ValueError naming what is wrong (an unknown quantity or joint, a joint missing or
    not taken)."""
    q = QUANTITIES.get(name)
    if q is None:
        raise ValueError(f"unknown quantity {name!r} (known: {', '.join(QUANTITIES)})")
    arm = load_arm_params()
    if q.joint == "required" and not joint:
        raise ValueError(f"quantity {name}: needs a joint (one of {list(arm.joint_names)})")
    if q.joint == "none" and joint:
        raise ValueError(f"quantity {name}: is the arm's, takes no joint")
    if joint and joint not in arm.joint_names:
        raise ValueError(f"quantity {name}: unknown joint {joint!r} (known: {list(arm.joint_names)})")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"quantity {name}: its values are numbers, got {value!r}")
    return q.sets(value, arm.index(joint) if joint else None, arm)
