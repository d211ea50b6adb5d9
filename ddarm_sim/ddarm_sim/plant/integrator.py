"""Fixed-step integration of the arm over one control period (zero-order hold).

The command is held over the period and integrated in ``substeps`` equal steps h.
Schemes:
- ``rk4`` (the default, PlantConfig.scheme): classical Runge-Kutta on (q, v), 4 dynamics
  evaluations per step.
- ``semi_implicit_euler``: v += h a(q, v); q += h v. First order, cheap, and (being
  symplectic for the rigid body) free of the secular energy drift of explicit Euler.
Coulomb friction is applied after either update as an impulse (friction.py).
The default, RK4 with one step per 1 ms period, comes from the accuracy test
(ddarm_sim/test/test_integrator.py, summarised in ddarm_description/README.md): for the same four
dynamics evaluations per period it conserves energy to ~1e-9 relative over 10 s where
semi-implicit Euler with 4 substeps drifts ~4e-4, and its trajectories agree with a
16-substep RK4 reference to better than one encoder count.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

import numpy as np

Scheme = Literal["semi_implicit_euler", "rk4"]
AccelFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


def semi_implicit_euler(q: np.ndarray, v: np.ndarray, h: float, accel: AccelFn) -> tuple[np.ndarray, np.ndarray]:
    v_new = v + h * accel(q, v)
    return q + h * v_new, v_new


def rk4(q: np.ndarray, v: np.ndarray, h: float, accel: AccelFn) -> tuple[np.ndarray, np.ndarray]:
    a1 = accel(q, v)
    q2, v2 = q + 0.5 * h * v, v + 0.5 * h * a1
    a2 = accel(q2, v2)
    q3, v3 = q + 0.5 * h * v2, v + 0.5 * h * a2
    a3 = accel(q3, v3)
    q4, v4 = q + h * v3, v + h * a3
    a4 = accel(q4, v4)
    q_new = q + h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
    v_new = v + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return q_new, v_new


SCHEMES: dict[str, Callable[..., tuple[np.ndarray, np.ndarray]]] = {
    "semi_implicit_euler": semi_implicit_euler,
    "rk4": rk4,
}
