"""DDArm's compiled core: the plant's tick and the servo law's tick in C++ (src/).

``ddarm_sim.plant.plant.Plant`` and ``ddarm simulate`` use it unless the Python core is
asked for (``core: python`` in a scenario's plant, or ``DDARM_CORE=python``); the Python
formulation (ddarm_sim/plant, ddarm_control/servo.py, joint_servo.py) is the readable reference and the
oracle of this module's tests.

``default_core()`` is the one rule of which core a run uses when nothing names one: the
environment's ``DDARM_CORE`` (``compiled`` or ``python``), else compiled. The plant
(``PlantConfig.core``) and the servo laws (``ddarm_control.servo.servo_law``) both follow it.
"""

import os
from typing import Literal

from ddarm_core._core import (
    CommandLayout,
    ComposedServos,
    DivergedError,
    JointServoCore,
    PlantCore,
    PlantSpec,
    ServoBank,
    ServoSpec,
    coulomb_impulse,
    feedforward_voltage,
    floor_rk4,
    run_ticks,
    servo_step,
)

Core = Literal["compiled", "python"]
CORES: tuple[Core, ...] = ("compiled", "python")


def default_core() -> Core:
    """The core a run uses when its configuration names none: DDARM_CORE, else compiled."""
    return check_core(os.environ.get("DDARM_CORE", "compiled") or "compiled", "DDARM_CORE")


def check_core(core: str | None, what: str = "core") -> Core:
    """``core`` itself when it names a core (None: the run's default); ValueError otherwise."""
    if core is None:
        return default_core()
    if core not in CORES:
        raise ValueError(f"{what} must be one of {sorted(CORES)}, got {core!r}")
    return core  # type: ignore[return-value]


__all__ = [
    "CORES",
    "Core",
    "check_core",
    "default_core",
    "CommandLayout",
    "ComposedServos",
    "DivergedError",
    "JointServoCore",
    "PlantCore",
    "PlantSpec",
    "ServoBank",
    "ServoSpec",
    "coulomb_impulse",
    "feedforward_voltage",
    "floor_rk4",
    "run_ticks",
    "servo_step",
]
