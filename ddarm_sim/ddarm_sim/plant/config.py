"""What a plant is built from (``PlantConfig``), its state, and what it reports each
tick (``Measurement``): the types of plant.py's interface."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ddarm_core import Core, check_core
from ddarm_sim.plant.integrator import SCHEMES, Scheme


@dataclass(frozen=True)
class PlantConfig:
    """How the plant is built. Defaults are the paper's arm; flags switch effects off."""

    control_period_s: float = 0.001
    substeps: int = 1
    scheme: Scheme = "rk4"
    payload_kg: float = 0.0
    gravity: bool = True
    back_emf: bool = True
    friction: bool = True
    end_stops: bool = True
    #: the velocity circuit's 1/128-of-full-scale steps and dead band (5.1); False: the
    #: true speed (clipped at full scale), for analyses that need a quantization-free loop
    velocity_quantization: bool = True
    inductance_h: tuple[float, ...] | None = None  # eq. (5)'s L per joint; None: neglected
    locked_joints: tuple[str, ...] = ()  # held still (3.4's single-link tests)
    velocity_noise_sd_rad_s: tuple[float, ...] | None = None
    position_noise_sd_rad: tuple[float, ...] | None = None
    torque_noise_sd_nm: tuple[float, ...] | None = None
    seed: int | None = None
    #: which core steps the plant: "compiled" (ddarm_core) or "python" (this module's
    #: formulation); None: the environment's DDARM_CORE, else "compiled"
    core: Core | None = None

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
