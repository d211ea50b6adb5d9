"""The computed-torque feedforward (eq. 18) against eq. (3) formed a second way: the
Lagrangian from the DH frames and Table 2 (ddarm_description.lagrangian), not the URDF
and Pinocchio; each component set of Fig. 12 by value."""

from __future__ import annotations

import numpy as np
import pytest

from ddarm_control.feedforward import COMPONENTS, Feedforward
from ddarm_description import lagrangian
from ddarm_description.params import load_arm_params

PARAMS = load_arm_params()
RNG = np.random.default_rng(20261214)
SAMPLES = [(RNG.uniform(PARAMS.lower, PARAMS.upper), RNG.normal(0, 1.5, 6), RNG.normal(0, 5.0, 6)) for _ in range(8)]


def friction(qd: np.ndarray) -> np.ndarray:
    """The data file's Coulomb and viscous friction (eq. 18's f_c and damping)."""
    return np.array(PARAMS.coulomb_friction) * np.sign(qd) + np.array(PARAMS.viscous_friction) * qd


def expected(components: str, q, qd, qdd) -> np.ndarray:
    if components == "none":
        return np.zeros(6)
    if components == "gravity":
        return lagrangian.gravity(PARAMS, q)
    if components == "gravity+damping+coulomb":
        return lagrangian.gravity(PARAMS, q) + friction(qd)
    return lagrangian.inverse_dynamics(PARAMS, q, qd, qdd) + friction(qd)


@pytest.mark.parametrize("components", COMPONENTS)
def test_each_component_set_equals_the_lagrangian(components):
    ff = Feedforward(PARAMS, components)
    for q, qd, qdd in SAMPLES:
        # finite differences of M and U: ~1e-6 relative; torques reach ~500 N m
        np.testing.assert_allclose(ff.torque(q, qd, qdd), expected(components, q, qd, qdd), rtol=1e-5, atol=1e-4)
    assert ff.add_velocity_term == (components in ("gravity+damping+coulomb", "full"))


def test_the_coriolis_terms_are_there():
    """Full minus gravity, friction and M qdd is the velocity product term, and it is large
    enough here that leaving it out would fail the test above."""
    q, qd, _ = SAMPLES[0]
    ff = Feedforward(PARAMS, "full")
    h = ff.torque(q, qd, np.zeros(6)) - lagrangian.gravity(PARAMS, q) - friction(qd)
    np.testing.assert_allclose(h, lagrangian.coriolis(PARAMS, q, qd), rtol=1e-5, atol=1e-4)
    assert np.abs(h).max() > 1.0
