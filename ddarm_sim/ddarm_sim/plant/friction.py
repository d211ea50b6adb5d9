"""Bearing and brush friction, eq. (18)'s f_c: Coulomb plus viscous (3.2, "small").

Coulomb friction is applied as an impulse over each integration step, solved so it
can only oppose motion: it stops a joint exactly (stiction, static = Coulomb level)
instead of flipping sign every step, so there is no chatter at zero speed.

For a step h with friction-free end velocity v_free and inverse mass matrix A, the
impulse p with |p_i| <= h Fc_i that gives v = v_free + A p is the one of maximal
dissipation: a joint either sticks (v_i = 0, |p_i| <= h Fc_i) or slides with the full
impulse opposing its motion. Joints the full impulse cannot stop keep it (fast path);
for the others a small active-set solve finds which stick.
"""

from __future__ import annotations

import numpy as np


def coulomb_impulse(v_free: np.ndarray, minv: np.ndarray, fc: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(impulse, stuck) for one step: the velocity change is ``minv @ impulse`` and the
    joints in ``stuck`` end the step at rest (their velocity is exactly zero)."""
    bound = h * fc
    impulse = -bound * np.sign(v_free)
    near = (np.abs(v_free) <= np.abs(minv) @ bound) & (bound > 0)
    if not near.any():
        return impulse, near
    stick = near.copy()
    for _ in range(2 * len(v_free) + 1):
        if stick.all():  # the arm at rest: one solve
            impulse = np.linalg.solve(minv, -v_free)
        elif stick.any():
            s = np.flatnonzero(stick)
            rest = ~stick
            rhs = -(v_free[s] + minv[np.ix_(s, rest)] @ impulse[rest])
            impulse[s] = np.linalg.solve(minv[np.ix_(s, s)], rhs)
        changed = False
        over = stick & (np.abs(impulse) > bound * (1.0 + 1e-12))
        if over.any():
            # the joint that most exceeds its friction bound slides at the bound
            worst = int(np.argmax(np.where(over, np.abs(impulse) / np.maximum(bound, 1e-300), 0.0)))
            impulse[worst] = np.sign(impulse[worst]) * bound[worst]
            stick[worst] = False
            changed = True
        else:
            v = v_free + minv @ impulse
            wrong = near & ~stick & (impulse * v > 0)  # friction pushing along the motion
            if wrong.any():
                stick |= wrong
                changed = True
        if not changed:
            break
    return impulse, stick


def viscous_torque(qd: np.ndarray, b: np.ndarray) -> np.ndarray:
    return -b * qd
