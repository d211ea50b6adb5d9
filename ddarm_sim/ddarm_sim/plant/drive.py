"""The drive system of each joint: servo amplifier and DC torque motor(s), 3.3.

Eqs. (4)-(9): tau = Kt I, V = R I + E + L dI/dt, E = Kt qdot, V = Ka u. With L = 0
(the paper's default, 3.3) this is eq. (8): tau = K* u - C qdot, K* = Ka Kt / R,
C = Kt^2 / R, summed over the two motors of joints 2 and 4 (common input u).
The amplifier input is clipped to the data file's input limit and the torque to the
peak torque (section 2). With ``inductance`` on, each motor's current is a state,
integrated implicitly (L/R is far shorter than a control period).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ddarm_description.params import ArmParams


@dataclass(frozen=True)
class DriveOutput:
    voltage: np.ndarray  # u after the input limit (V)
    torque: np.ndarray  # motor torque after the peak limit (N m)
    current: np.ndarray  # summed armature current (A)
    back_emf: np.ndarray  # E of the first motor (V)
    saturated: np.ndarray  # bool: input or torque limit active


class DriveModel:
    """Per-joint drive, vectorised over the six joints and their motors."""

    def __init__(self, params: ArmParams, back_emf: bool = True, inductance_h: np.ndarray | None = None) -> None:
        self.kstar = np.array(params.kstar)
        self.c = np.array(params.back_emf_damping) if back_emf else np.zeros(6)
        self.u_limit = np.array(params.input_limit)
        self.tau_limit = np.array(params.peak_torque)
        self._neg_tau_limit = -self.tau_limit
        self._neg_u_limit = -np.array(params.input_limit)
        motors = [(i, m) for i, j in enumerate(params.joints) for m in j.actuator.motors]
        self._joint_of_motor = np.array([i for i, _ in motors])
        # Kt as the joint sees it: r Kt (eq. 13 torque, eq. 14 back-EMF; r = 1 direct)
        self._kt = np.array([params.joints[i].actuator.gear_ratio * m.kt_nm_per_a for i, m in motors])
        self._ka = np.array([m.ka for _, m in motors])
        self._r = np.array([m.r_ohm for _, m in motors])
        self._emf_scale = 1.0 if back_emf else 0.0
        if inductance_h is not None:
            ind = np.asarray(inductance_h, dtype=float)
            if ind.shape != (6,) or np.any(ind < 0):
                raise ValueError(f"inductance_h must be 6 values >= 0, got {ind!r}")
            self._l = ind[self._joint_of_motor]
        else:
            self._l = np.zeros(len(motors))
        self.electrical_state = self._l.any()
        self.motor_current = np.zeros(len(motors))
        self._first_motor = np.unique(self._joint_of_motor, return_index=True)[1]
        self._emf_kt = self._emf_scale * self._kt  # E = Kt qdot per motor
        self._emf_kt_first = self._emf_scale * self._kt[self._first_motor]

    def torque_from(self, kstar_u: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Eq. (8), K* u - C qdot, with the peak limit (L = 0), for a precomputed K* u:
        the integrator's stages hold u over the period, so K* u is computed once per step."""
        return np.minimum(np.maximum(kstar_u - self.c * qd, self._neg_tau_limit), self.tau_limit)

    def limit_input(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        u_sat = np.minimum(np.maximum(u, self._neg_u_limit), self.u_limit)
        return u_sat, u_sat != u

    def torque(self, u_sat: np.ndarray, qd: np.ndarray, h: float) -> DriveOutput:
        """Drive output for a held input over a step h; advances the currents if L > 0."""
        qd_m = qd[self._joint_of_motor]
        if self.electrical_state:
            drive_v = self._ka * u_sat[self._joint_of_motor] - self._emf_kt * qd_m
            with np.errstate(divide="ignore", invalid="ignore"):
                implicit = (self.motor_current + h / self._l * drive_v) / (1.0 + h * self._r / self._l)
            self.motor_current = np.where(self._l > 0, implicit, drive_v / self._r)
            current_m = self.motor_current
            tau_raw = np.bincount(self._joint_of_motor, self._kt * current_m, minlength=6)
        else:
            tau_raw = self.kstar * u_sat - self.c * qd
            current_m = (self._ka * u_sat[self._joint_of_motor] - self._emf_kt * qd_m) / self._r
        tau = np.minimum(np.maximum(tau_raw, self._neg_tau_limit), self.tau_limit)
        current = np.bincount(self._joint_of_motor, current_m, minlength=6)
        back_emf = self._emf_kt_first * qd
        return DriveOutput(u_sat, tau, current, back_emf, tau != tau_raw)
