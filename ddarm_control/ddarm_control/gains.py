"""Gain design from the model (sections 5.1-5.2, Table 4).

Single-link model under velocity feedback (Fig. 3, eqs. 8 and 20):
    J theta'' = K* u - C theta',   u = Kp (theta_r - theta) - Kv theta'
    => J s^2 + C' s + K* Kp = 0,   C' = C + K* Kv  (= Kv*, eq. 20)

Velocity gain from the time constant under feedback tau (Table 4: 0.092, 0.019,
0.017 s for joints 1, 4, 6): the first-order velocity loop has tau = J / C', so
    C' = J_ii / tau,   Kv = (C' - C) / K*                          [V s/rad]
For joints 2, 3 and 5, which Table 4 does not list, the RULE used here: each gets
the improvement ratio T/tau of its listed neighbour of the same drive family
(joint 2 from joint 1: 9.6; joint 3 from joint 4: 15.2; joint 5 from joint 6: 6.5),
applied to its own open-loop T = J_ii / C.

Position gain for a damping factor zeta (5.2: 0.9-1, default 0.95):
    omega_n = C' / (2 zeta J),   Kp = J omega_n^2 / K* = C'^2 / (4 zeta^2 J K*)   [V/rad]

Upper limit on Kv from the velocity quantization (5.1, Fig. 8): near the minimum
detectable speed the reading alternates between 0 and one quantum q; each flip
changes the torque by K* Kv q, which changes the speed within one measurement period
dt by K* Kv q dt / J. When that exceeds one quantum the reading flips every period
and the joint vibrates: Kv_max = J / (K* dt). dt is the velocity sampling period
(here the control period; the paper's circuit is not described, so its limit is
not reproduced: see README).

J_ii is the model's M_ii at the configuration of the experiment (5.2).

The same design serves section 4's geared comparison arm (indirect_drive.py): the
targets tau and zeta are the direct-drive arm's, the gains are computed for the
geared J and r^2 C. Where the gears alone already damp the joint below tau, the
velocity gain is 0 (a negative Kv, positive velocity feedback, is not used).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ddarm_description.indirect_drive import direct_drive_arm
from ddarm_description.model import Arm
from ddarm_description.params import ArmParams

DEFAULT_DAMPING_FACTOR = 0.95
#: joint (0-based) -> listed Table 4 joint whose improvement ratio it borrows
NEIGHBOUR = {0: 0, 1: 0, 2: 3, 3: 3, 4: 5, 5: 5}


@dataclass(frozen=True)
class JointGains:
    """Gains of one joint, in the project's units (eq. 20)."""

    kp_v_per_rad: float
    kv_v_s_per_rad: float
    inertia_kg_m2: float  # J_ii used for the design
    feedback_time_constant_s: float
    damping_factor: float
    kstar_nm_per_v: float

    @property
    def natural_frequency_rad_s(self) -> float:
        """omega_n = sqrt(K* Kp / J)."""
        return float(np.sqrt(self.kp_v_per_rad * self.kstar_nm_per_v / self.inertia_kg_m2))


def inertia_at(arm: Arm | ArmParams, q: np.ndarray, payload_kg: float = 0.0) -> np.ndarray:
    """Diagonal of M(q): the single-link inertias J_ii at configuration q (``Arm.inertias``)."""
    return Arm.of(arm, payload_kg).inertias(q)


def feedback_time_constants(params: ArmParams, inertia: np.ndarray) -> np.ndarray:
    """tau per joint: Table 4 for joints 1, 4, 6; the neighbour rule for 2, 3, 5."""
    ident = params.identification
    listed = {
        params.index(n): (t_open, t_fb)
        for n, t_open, t_fb in zip(ident.joints, ident.open_loop_time_constant_s, ident.feedback_time_constant_s)
    }
    taus = np.empty(6)
    for i in range(6):
        if i in listed:
            taus[i] = listed[i][1]
        else:
            t_open_ref, t_fb_ref = listed[NEIGHBOUR[i]]
            taus[i] = inertia[i] / params.back_emf_damping[i] / (t_open_ref / t_fb_ref)
    return taus


def velocity_gain(inertia: float, tau: float, c: float, kstar: float) -> float:
    """Kv = (J/tau - C) / K*, at least 0."""
    return max(0.0, (inertia / tau - c) / kstar)


def position_gain(inertia: float, c_eff: float, kstar: float, zeta: float) -> float:
    """Kp = C'^2 / (4 zeta^2 J K*): damping factor zeta of J s^2 + C' s + K* Kp."""
    if not 0.0 < zeta:
        raise ValueError(f"damping factor must be > 0, got {zeta}")
    return c_eff**2 / (4.0 * zeta**2 * inertia * kstar)


def design_gains(
    arm: Arm | ArmParams, q: np.ndarray, zeta: float = DEFAULT_DAMPING_FACTOR, payload_kg: float = 0.0
) -> list[JointGains]:
    """Kv and Kp of all six joints for the configuration q of the experiment."""
    arm = Arm.of(arm, payload_kg)
    params = arm.params
    inertia = arm.inertias(q)
    direct = direct_drive_arm(params)  # the targets are the direct-drive arm's
    direct_inertia = inertia if direct == params else inertia_at(direct, q, payload_kg)
    taus = feedback_time_constants(direct, direct_inertia)
    out = []
    for i in range(6):
        c, kstar = params.back_emf_damping[i], params.kstar[i]
        kv = velocity_gain(inertia[i], taus[i], c, kstar)
        kp = position_gain(inertia[i], c + kstar * kv, kstar, zeta)
        out.append(JointGains(kp, kv, float(inertia[i]), float(taus[i]), zeta, float(kstar)))
    return out


def quantization_kv_limit(inertia: float, kstar: float, sample_period_s: float) -> float:
    """Kv above which the quantized velocity reading chatters at slow speed (5.1)."""
    return inertia / (kstar * sample_period_s)


def chatters(kv: float, inertia: float, kstar: float, sample_period_s: float) -> bool:
    return kv >= quantization_kv_limit(inertia, kstar, sample_period_s)


def closed_loop_poles(inertia: float, c: float, kstar: float, kp: float, kv: float) -> np.ndarray:
    """Roots of J s^2 + (C + K* Kv) s + K* Kp."""
    return np.roots([inertia, c + kstar * kv, kstar * kp])
