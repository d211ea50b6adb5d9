"""What a plant is built from (``PlantConfig``), its state, and what it reports each
tick (``Measurement``): the types of plant.py's interface."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ddarm_core import Core, check_core
from ddarm_description.strict_yaml import parameter_doc
from ddarm_sim.plant.integrator import SCHEMES, Scheme


@dataclass(frozen=True)
class PlantConfig:
    """How the plant is built. Defaults are the paper's arm; flags switch effects off.
    Each field but the period is a parameter of the plant node, of the same name, type
    and default (ddarm_sim/graph/node_parameters.py declares them from here)."""

    control_period_s: float = 0.001
    substeps: int = field(default=1, metadata=parameter_doc("integration steps per control period", "", 1, 64))
    scheme: Scheme = field(default="rk4", metadata=parameter_doc("integration scheme"))
    payload_kg: float = field(
        default=0.0, metadata=parameter_doc("point mass at the tip (section 2: at most 6 kg)", "kg", 0, 6)
    )
    gravity: bool = field(default=True, metadata=parameter_doc("gravity on"))
    back_emf: bool = field(default=True, metadata=parameter_doc("the motors' back-EMF (eq. 5) on"))
    friction: bool = field(default=True, metadata=parameter_doc("Coulomb and viscous friction on"))
    end_stops: bool = field(default=True, metadata=parameter_doc("the joints' end stops (data file end_stops) on"))
    velocity_quantization: bool = field(
        default=True,
        metadata=parameter_doc(
            "the velocity circuit's 1/128-of-full-scale steps and dead band (5.1); off: the true speed "
            "(clipped at full scale), for analyses that need a quantization-free loop"
        ),
    )
    inductance_h: tuple[float, ...] | None = field(
        default=None, metadata=parameter_doc("eq. (5)'s motor inductance L per joint (not set: neglected)", "H")
    )
    locked_joints: tuple[str, ...] = field(
        default=(), metadata=parameter_doc("joints held still (3.4 single-link tests)")
    )
    velocity_noise_sd_rad_s: tuple[float, ...] | None = field(
        default=None,
        metadata=parameter_doc("velocity measurement noise sd per joint (needs a seed; not set: none)", "rad/s"),
    )
    position_noise_sd_rad: tuple[float, ...] | None = field(
        default=None,
        metadata=parameter_doc("position measurement noise sd per joint (needs a seed; not set: none)", "rad"),
    )
    torque_noise_sd_nm: tuple[float, ...] | None = field(
        default=None, metadata=parameter_doc("torque disturbance noise sd per joint and tick (needs a seed)", "N m")
    )
    seed: int | None = field(default=None, metadata=parameter_doc("noise seed (not set: no noise)", "", 0, 2**31 - 1))
    core: Core | None = field(
        default=None,
        metadata=parameter_doc(
            "the core that steps the plant: compiled (ddarm_core) or python (this package's formulation); "
            "not set: the environment's DDARM_CORE, else compiled"
        ),
    )

    def __post_init__(self) -> None:
        object.__setattr__(self, "core", check_core(self.core))
        if not (self.control_period_s > 0 and np.isfinite(self.control_period_s)):
            raise ValueError(f"control_period_s must be > 0, got {self.control_period_s}")
        if self.substeps < 1:
            raise ValueError(f"substeps must be >= 1, got {self.substeps}")
        if self.scheme not in SCHEMES:
            raise ValueError(f"scheme must be one of {sorted(SCHEMES)}, got {self.scheme!r}")
        for name in ("inductance_h", "velocity_noise_sd_rad_s", "position_noise_sd_rad", "torque_noise_sd_nm"):
            value = getattr(self, name)
            if value is not None and (len(value) != 6 or min(value) < 0):
                raise ValueError(f"{name} needs 6 values >= 0, got {value}")
        # noise of SD 0 is no noise: one configuration, however a caller spells it (zeros
        # from a parameters file, None from a scenario), so every path draws the same numbers
        for name in ("velocity_noise_sd_rad_s", "position_noise_sd_rad", "torque_noise_sd_nm"):
            value = getattr(self, name)
            if value is not None and max(value) == 0:
                object.__setattr__(self, name, None)
            elif value is not None and self.seed is None:
                raise ValueError(f"{name} needs a seed (noise is drawn from a seeded generator)")


@dataclass(frozen=True)
class PlantState:
    tick: int
    q: np.ndarray
    v: np.ndarray


class Measurement(NamedTuple):
    """What the plant reports at tick k (t = k * period): sensors, truth and drives.

    Every array is read-only: the plant hands out its own state without copying it.
    """

    tick: int
    time_s: float
    position: np.ndarray  # encoder reading (rad)
    velocity: np.ndarray  # velocity-circuit reading (rad/s)
    true_position: np.ndarray
    true_velocity: np.ndarray
    true_acceleration: np.ndarray  # mean over the last period
    torque: np.ndarray  # motor torque applied over the last period (N m)
    voltage: np.ndarray  # u applied over the last period (V)
    current: np.ndarray
    back_emf: np.ndarray
    friction: np.ndarray  # mean friction torque over the last period (N m)
    saturated: np.ndarray
    at_limit: np.ndarray
    faulted: np.ndarray
