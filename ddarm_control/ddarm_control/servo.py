"""The per-joint servo law (Fig. 3, eqs. 19-20), ROS-free, explicit state and dt.

    u = Kp C_lag(theta_r - theta_m) - f_brake(theta'_m) + u_ff
    u_ff = (tau_r + [Kv* theta'_r]) / K*,   Kv* = C + K* Kv          (eq. 20)

theta_m and theta'_m are the *measured* encoder and velocity-circuit signals. With
u_ff this gives eq. (19): tau = tau_r + Kp* (theta_r - theta) + Kv* (theta'_r - theta').
The position term is clipped to the position-signal range (speed_limit.py's
assumption); f_brake is the velocity feedback with the speed-limit brake (5.3);
C_lag the optional phase-lag compensator (7.1).

``ServoLaw`` is the law's readable formulation and the oracle of the tests;
``CompiledServoLaw`` runs the same tick in the compiled core (ddarm_core's servo_tick.hpp,
the same arithmetic in the same order: the same bits, ddarm_core/test). ``servo_law``
builds the one the run's core names (``ddarm_core.default_core``), so the servo nodes,
``ddarm simulate`` and the paper's servo as a controller run one law.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import ddarm_core
from ddarm_core import Core

from .lag_compensator import LagCompensator
from .speed_limit import SpeedLimit


@dataclass(frozen=True)
class ServoConfig:
    joint_name: str
    kp: float  # V/rad
    kv: float  # V s/rad
    kstar: float  # N m/V
    back_emf_damping: float  # C, N m s/rad
    input_limit: float  # V: amplifier input range
    position_signal_limit: float  # V: range of the position term Kp e
    speed_limit: SpeedLimit
    lag: LagCompensator | None = None

    def __post_init__(self) -> None:
        for name in ("kp", "kv", "kstar", "input_limit"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{self.joint_name}: {name} must be finite and >= 0, got {value}")

    @property
    def kv_star(self) -> float:
        """Kv* = C + K* Kv (eq. 20), N m s/rad."""
        return self.back_emf_damping + self.kstar * self.kv

    @property
    def kp_star(self) -> float:
        """Kp* = K* Kp (eq. 20), N m/rad."""
        return self.kstar * self.kp


class ServoState(NamedTuple):
    lag_state: float = 0.0
    last_velocity: float | None = None  # the previous period's velocity reading (the brake's)


class ServoOutput(NamedTuple):
    voltage: float
    feedforward: float
    error: float
    brake_active: bool
    saturated: bool


class ServoLaw:
    """One joint's controller. ``step`` is a pure function of its arguments."""

    def __init__(self, config: ServoConfig) -> None:
        self.config = config

    def feedforward_voltage(self, tau_ff: float, velocity_ref: float, add_velocity_term: bool) -> float:
        """u_ff = (tau_r + Kv* theta'_r) / K* (eq. 19-20; the velocity term is optional)."""
        c = self.config
        tau = tau_ff + (c.kv_star * velocity_ref if add_velocity_term else 0.0)
        return tau / c.kstar

    def step(
        self, state: ServoState, position_ref: float, position: float, velocity: float, u_ff: float, dt: float
    ) -> tuple[ServoState, ServoOutput]:
        c = self.config
        error = position_ref - position
        shaped = c.lag.output(state.lag_state, error) if c.lag is not None else error
        position_term = min(max(c.kp * shaped, -c.position_signal_limit), c.position_signal_limit)
        velocity_term, brake = c.speed_limit.feedback(velocity, state.last_velocity)
        u = position_term - velocity_term + u_ff
        saturated = abs(u) > c.input_limit
        lag_state = state.lag_state
        if c.lag is not None and not (saturated and u * error > 0):  # anti-windup
            lag_state = c.lag.next_state(state.lag_state, error, dt)
        return ServoState(lag_state, velocity), ServoOutput(u, u_ff, error, brake, saturated)


class CompiledServoLaw(ServoLaw):
    """``ServoLaw`` with its tick in the compiled core: the same arguments and results."""

    def __init__(self, config: ServoConfig) -> None:
        super().__init__(config)
        self.spec = compiled_spec(config)

    def feedforward_voltage(self, tau_ff: float, velocity_ref: float, add_velocity_term: bool) -> float:
        return ddarm_core.feedforward_voltage(self.spec, tau_ff, velocity_ref, add_velocity_term)

    def step(
        self, state: ServoState, position_ref: float, position: float, velocity: float, u_ff: float, dt: float
    ) -> tuple[ServoState, ServoOutput]:
        lag_state, u, error, brake, saturated = ddarm_core.servo_step(
            self.spec, state.lag_state, state.last_velocity, position_ref, position, velocity, u_ff, dt
        )
        return ServoState(lag_state, velocity), ServoOutput(u, u_ff, error, brake, saturated)


def servo_law(config: ServoConfig, core: Core | None = None) -> ServoLaw:
    """The law of ``config`` in ``core`` ("compiled" or "python"; None: the run's default)."""
    return CompiledServoLaw(config) if ddarm_core.check_core(core) == "compiled" else ServoLaw(config)


def compiled_spec(config: ServoConfig) -> ddarm_core.ServoSpec:
    """The law's numbers for the compiled core (ddarm_core.ServoSpec)."""
    spec = ddarm_core.ServoSpec()
    spec.kp, spec.kv, spec.kstar = config.kp, config.kv, config.kstar
    spec.back_emf_damping, spec.input_limit = config.back_emf_damping, config.input_limit
    spec.position_signal_limit = config.position_signal_limit
    limit = config.speed_limit
    spec.brake_kv, spec.brake_speed, spec.brake_factor = limit.kv, limit.brake_speed, limit.brake_factor
    spec.lookahead_periods, spec.quantum = limit.lookahead_periods, limit.quantum
    if config.lag is not None:
        spec.has_lag, spec.lag_zero, spec.lag_ratio = True, config.lag.zero_rad_s, config.lag.ratio
    return spec
