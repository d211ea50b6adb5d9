"""Servo stiffness (7.2, Table 5, eqs. 21-23), in-process on the full Plant.

A force F at the tip of link i (distance l from the joint axis, perpendicular) is a
disturbing torque f_d = F l on joint i (eq. 22's set-up, the assumption of eq. 21);
the joint deflects by e = f_d / Kp* (eq. 21), the tip by d = l e, and the servo
stiffness is Ks = F / d (eq. 23). Measured as the steady change of the true joint
angle when the torque is applied, with and without the phase-lag compensator
(7.1, 10x low-frequency gain). The load and friction (off) are the data file's
``stiffness`` section (ASSUMPTIONs with their reasons).

Every joint is measured as built, velocity quantization on: with the lag's zero a
decade below the crossover (lag_compensator.py) the compensated loop is stable even
inside the velocity dead band, where the velocity loop is open. The load is applied
after 0.5 s and the deflection read after SETTLE_TIME_CONSTANTS of the closed loop's
slowest time constant (the pole the lag leaves near its zero: 3.4 s for joint 1).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ddarm_control.controller import ControllerSpec, JointControl, servo_config
from ddarm_control.feedforward import Feedforward
from ddarm_control.lag_compensator import slowest_time_constant
from ddarm_control.servo import ServoState, servo_law
from ddarm_description.params import ArmParams, load_arm_params
from ddarm_sim.experiments.rows import Progress, Row
from ddarm_sim.plant.disturbance import Disturbance
from ddarm_sim.plant.plant import Plant, PlantConfig

#: the deflection is read after this many of the slowest closed-loop time constants
#: (e^-8: the rest of the tail is 0.03 % of it)
SETTLE_TIME_CONSTANTS = 8.0

#: the deflection is the mean over this much time before it is read (encoder and velocity
#: quantization make the true angle ripple by a fraction of a count)
READ_WINDOW_S = 0.2


@dataclass(frozen=True)
class StiffnessResult:
    joint: str
    link_length_m: float
    force_n: float
    deflection_rad: float  # after settle_s under the load
    ks_n_per_mm: float
    ks_eq21_n_per_mm: float  # Kp* / l^2, eq. (21)-(23)
    settle_s: float
    control_period_s: float
    unloaded_rad: float  # the true angle before the load (READ_WINDOW_S mean)
    #: the true angle at each tick after the load was applied
    trace_rad: np.ndarray = field(repr=False, compare=False)

    def deflection_at(self, t_s: float) -> float:
        """The deflection read ``t_s`` after the load was applied (READ_WINDOW_S mean)."""
        end = int(round(t_s / self.control_period_s))
        if not 0 < end <= len(self.trace_rad):
            raise ValueError(f"{t_s} s is outside the {self.settle_s} s measured")
        return _deflection(self.trace_rad, end, self.control_period_s, self.unloaded_rad)


def _ticks(seconds: float, dt: float) -> int:
    return max(int(seconds / dt), 1)


def _deflection(trace: np.ndarray, end: int, dt: float, unloaded: float) -> float:
    """|mean of the true angle over the READ_WINDOW_S before tick ``end`` - unloaded|."""
    return float(abs(trace[max(end - _ticks(READ_WINDOW_S, dt), 0) : end].mean() - unloaded))


def settle_time_s(params: ArmParams, joint: str, q0: np.ndarray, compensated: bool) -> float:
    """SETTLE_TIME_CONSTANTS of the closed loop's slowest time constant: when the
    deflection is read unless another time is asked for."""
    i = params.index(joint)
    spec = ControllerSpec(joints={joint: JointControl(lag_compensator=compensated)})
    cfg = servo_config(params, spec, joint, q0)
    return SETTLE_TIME_CONSTANTS * slowest_time_constant(
        _inertia(params, q0, i), cfg.back_emf_damping, cfg.kv_star, cfg.kp_star, cfg.lag
    )


def measure_stiffness(
    params: ArmParams,
    joint: str,
    link_length_m: float,
    q0: np.ndarray,
    compensated: bool,
    settle_s: float | None = None,
) -> StiffnessResult:
    i = params.index(joint)
    spec = ControllerSpec(joints={joint: JointControl(lag_compensator=compensated)})
    servos = [servo_law(servo_config(params, spec, name, q0)) for name in params.joint_names]
    cfg = servos[i].config
    tau_g = Feedforward(params, "gravity").torque(q0, np.zeros(6), np.zeros(6))
    force = params.stiffness.load_fraction_of_peak_torque * params.peak_torque[i] / link_length_m
    if settle_s is None:
        settle_s = settle_time_s(params, joint, q0, compensated)
    plant = Plant(params, PlantConfig(friction=params.stiffness.friction), q0)
    dt = plant.config.control_period_s
    states = [ServoState() for _ in range(6)]
    m = plant.measure()

    def run(seconds: float) -> np.ndarray:
        nonlocal m
        hist = []
        for _ in range(int(seconds / dt)):
            u = np.empty(6)
            for k, servo in enumerate(servos):
                uff = servo.feedforward_voltage(float(tau_g[k]), 0.0, False)
                states[k], out = servo.step(
                    states[k], float(q0[k]), float(m.position[k]), float(m.velocity[k]), uff, dt
                )
                u[k] = out.voltage
            m = plant.step(u)
            hist.append(m.true_position[i])
        return np.array(hist)

    before = run(0.5)
    torque = np.zeros(6)
    torque[i] = force * link_length_m
    plant.set_disturbance(Disturbance(joint_torque_nm=tuple(torque)))
    unloaded = float(before[-_ticks(READ_WINDOW_S, dt) :].mean())
    after = run(settle_s)
    deflection = _deflection(after, len(after), dt, unloaded)
    d_mm = deflection * link_length_m * 1e3
    return StiffnessResult(
        joint,
        link_length_m,
        force,
        deflection,
        force / d_mm,
        cfg.kp_star
        * (params.results.lag_compensator_low_frequency_gain if compensated else 1.0)
        / link_length_m**2
        * 1e-3,
        settle_s,
        dt,
        unloaded,
        after,
    )


def _inertia(params: ArmParams, q0: np.ndarray, i: int) -> float:
    from ddarm_control.gains import inertia_at

    return float(inertia_at(params, q0)[i])


# -- the rows of `ddarm reproduce --all` --------------------------------------------
def report_rows(out: Path, progress: Progress) -> list[Row]:

    arm = load_arm_params()
    st = arm.results.servo_stiffness
    q = np.radians([0.0, 45.0, 0.0, 0.0, 0.0, 0.0])
    rows = []
    for name, length, ks0, ks1 in zip(
        st.joints, st.link_length_m, st.ks_uncompensated_n_per_mm, st.ks_compensated_n_per_mm
    ):
        r0 = measure_stiffness(arm, name, length, q, compensated=False)
        r1 = measure_stiffness(arm, name, length, q, compensated=True)
        progress.step(f"stiffness {name}")
        note = "the paper's Ks does not follow from the gains of 5.2 (eq. 21: Ks = Kp*/l^2)"
        rows.append(Row("Table 5 (7.2)", f"{name} Ks without compensation (N/mm)", ks0, r0.ks_n_per_mm, note))
        rows.append(Row("Table 5 (7.2)", f"{name} Ks with compensation (N/mm)", ks1, r1.ks_n_per_mm, note))
        rows.append(
            Row(
                "Table 5 (7.2)",
                f"{name} Ks eq. 21 without compensation (N/mm)",
                ks0,
                r0.ks_eq21_n_per_mm,
                "Kp* / l^2 from the designed Kp",
            )
        )
        rows.append(
            Row(
                "Table 5 (7.2)",
                f"{name} Ks ratio with/without",
                ks1 / ks0,
                r1.ks_n_per_mm / r0.ks_n_per_mm,
                "the same compensator and plant as Fig. 14 (velocity quantization on)",
            )
        )
    return rows
