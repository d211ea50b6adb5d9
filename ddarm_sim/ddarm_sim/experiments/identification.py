"""Frequency response and identification of single-link drives (3.4, Figs. 4-6, Table 4).

Joint i is driven with sinusoidal amplifier inputs while the other joints are held
(section 3.4: "all the other joints are mechanically immobilized"; gravity and
friction neglected), open loop (u = excitation) or under velocity feedback
(u = excitation - Kv * measured velocity). Gain and phase of the position against u
at each frequency come from a least-squares fit of the fundamental (with a linear
drift term: the open loop integrates). G(s) = K / (s (T s + 1)) is then fitted to
the complex response by least squares (scipy.optimize.least_squares), giving T and K
(eqs. 11-12). Runs in-process on the same Plant the graph uses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ddarm_description.params import ArmParams
from ddarm_sim.plant.plant import Plant, PlantConfig


@dataclass(frozen=True)
class FrequencyResponse:
    frequency_hz: np.ndarray
    response: np.ndarray  # complex theta / u (rad/V)


@dataclass(frozen=True)
class FirstOrderFit:
    time_constant_s: float
    gain: float  # K (rad/s per V)

    def response(self, frequency_hz: np.ndarray) -> np.ndarray:
        s = 2j * np.pi * np.asarray(frequency_hz)
        return self.gain / (s * (self.time_constant_s * s + 1.0))


def measure_response(
    params: ArmParams,
    joint: int,
    q0: np.ndarray,
    frequencies_hz: np.ndarray,
    amplitude_v: float,
    kv: float = 0.0,
    quantized: bool = True,
    cycles: int = 4,
) -> FrequencyResponse:
    locked = tuple(n for k, n in enumerate(params.joint_names) if k != joint)
    out = []
    for f in frequencies_hz:
        plant = Plant(params, PlantConfig(gravity=False, friction=False, end_stops=False, locked_joints=locked), q0)
        dt = plant.config.control_period_s
        n = int(math.ceil(cycles / f / dt))
        t = np.arange(n) * dt
        u_in = amplitude_v * np.sin(2 * np.pi * f * t)
        y = np.empty(n)
        m = plant.measure()
        u = np.zeros(6)
        for k in range(n):
            y[k] = (m.position if quantized else m.true_position)[joint]
            vel = (m.velocity if quantized else m.true_velocity)[joint]
            u[joint] = u_in[k] - kv * vel
            m = plant.step(u)
        keep = t >= t[-1] / 2  # after the transient
        w = 2 * np.pi * f
        basis = np.column_stack([np.ones(keep.sum()), t[keep], np.sin(w * t[keep]), np.cos(w * t[keep])])
        c = np.linalg.lstsq(basis, y[keep], rcond=None)[0]
        # y = a sin + b cos = Im{(a + j b) e^{jwt}} and u = Im{A e^{jwt}}: G = (a + j b) / A
        out.append((c[2] + 1j * c[3]) / amplitude_v)
    return FrequencyResponse(np.asarray(frequencies_hz, dtype=float), np.array(out))


def fit_first_order(fr: FrequencyResponse) -> FirstOrderFit:
    """Least squares of log-magnitude and phase errors of K/(s(Ts+1))."""

    def residual(x):
        model = FirstOrderFit(math.exp(x[0]), math.exp(x[1])).response(fr.frequency_hz)
        ratio = fr.response / model
        return np.concatenate([np.log(np.abs(ratio)), np.angle(ratio)])

    guess = [math.log(0.1), math.log(abs(fr.response[0]) * 2 * np.pi * fr.frequency_hz[0])]
    sol = least_squares(residual, guess)
    return FirstOrderFit(math.exp(sol.x[0]), math.exp(sol.x[1]))
