"""DDArm's compiled core: the plant's tick and the servo law's tick in C++ (src/).

``ddarm_sim.plant.plant.Plant`` and ``ddarm simulate`` use it unless the Python core is
asked for (``core: python`` in a scenario's plant, or ``DDARM_CORE=python``); the Python
formulation (ddarm_sim/plant, ddarm_control/servo.py) is the readable reference and the
oracle of this module's tests.
"""

from ddarm_core._core import (
    DivergedError,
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

__all__ = [
    "DivergedError",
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
