"""The URDF (through Pinocchio) against Tables 1 and 2 computed directly from DH."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ddarm_description import lagrangian
from ddarm_description.kinematics import dh_frames
from ddarm_description.model import build_model
from ddarm_description.params import load_arm_params
from ddarm_description.paths import urdf_path
from ddarm_description.urdf_generator import generate_urdf

PARAMS = load_arm_params()
RNG_SEED = 20261213


def random_configurations(n: int = 100) -> np.ndarray:
    rng = np.random.default_rng(RNG_SEED)
    return rng.uniform(PARAMS.lower, PARAMS.upper, size=(n, 6))


def dh_mass_matrix(q: np.ndarray) -> np.ndarray:
    return lagrangian.mass_matrix(PARAMS, q)


def dh_potential(q: np.ndarray) -> float:
    return lagrangian.potential(PARAMS, q)


@pytest.fixture(scope="module")
def model() -> pin.Model:
    return build_model(PARAMS)


def test_committed_urdf_equals_fresh_generation():
    assert urdf_path().read_text() == generate_urdf(PARAMS), "urdf/ddarm.urdf is stale: run `make urdf`"


def test_forward_kinematics_matches_dh_chain(model):
    data = model.createData()
    for q in random_configurations():
        pin.framesForwardKinematics(model, data, q)
        for i, frame in enumerate(dh_frames(PARAMS, q)[1:], start=1):
            pose = data.oMf[model.getFrameId(f"dh_frame_{i}")]
            assert np.abs(pose.translation - frame[:3, 3]).max() < 1e-9
            rel = pin.log3(pose.rotation.T @ frame[:3, :3])
            assert np.linalg.norm(rel) < 1e-9


def test_mass_matrix_matches_table_2_through_dh_frames(model):
    data = model.createData()
    for q in random_configurations(30):
        m = pin.crba(model, data, q)
        m = np.triu(m) + np.triu(m, 1).T
        np.testing.assert_allclose(m, dh_mass_matrix(q), atol=1e-9)


def test_mass_matrix_symmetric_positive_definite(model):
    data = model.createData()
    for q in random_configurations(30):
        m = pin.crba(model, data, q)
        m = np.triu(m) + np.triu(m, 1).T
        assert np.linalg.eigvalsh(m).min() > 0


def test_rnea_and_aba_are_inverse(model):
    data = model.createData()
    rng = np.random.default_rng(RNG_SEED + 1)
    for q in random_configurations(30):
        v, a = rng.normal(size=6), rng.normal(size=6)
        tau = pin.rnea(model, data, q, v, a)
        np.testing.assert_allclose(pin.aba(model, data, q, v, tau), a, atol=1e-9)


def test_gravity_torque_matches_potential_gradient(model):
    """Gravity torque at q = 0 (and elsewhere) equals dU/dq of eq. (2) from DH frames."""
    data = model.createData()
    for q in [np.zeros(6), *random_configurations(5)]:
        eps = 1e-6
        grad = np.array([(dh_potential(q + eps * e) - dh_potential(q - eps * e)) / (2 * eps) for e in np.eye(6)])
        np.testing.assert_allclose(pin.computeGeneralizedGravity(model, data, q), grad, atol=1e-5)
    # by hand at q = 0: joint 2 carries links 2-6; joints 1, 3, 5 turn about vertical axes
    g0 = pin.computeGeneralizedGravity(model, data, np.zeros(6))
    assert g0[0] == pytest.approx(0.0, abs=1e-12)
    assert g0[2] == pytest.approx(0.0, abs=1e-12)


def test_identified_inertias_regression(model):
    """M_11 at theta_2 = 0, 45, 90 deg and M_44, M_66 at q = 0, against Table 4's T*C.

    Table 4 gives J_11 = 16.08, J_44 = 0.668, J_66 = 0.0164 kg m^2. The model (Table 2
    only) gives the values asserted here; README explains the gaps (rotors of the
    identified drive, gripper, cables: not in Table 2).
    """
    data = model.createData()
    m11 = []
    for deg in (0.0, 45.0, 90.0):
        q = np.zeros(6)
        q[1] = np.radians(deg)
        m11.append(pin.crba(model, data, q)[0, 0])
    m = pin.crba(model, data, np.zeros(6))
    assert m11 == pytest.approx([5.0082, 16.3567, 26.4944], abs=1e-3)
    assert m[3, 3] == pytest.approx(0.61495, abs=1e-4)
    assert m[5, 5] == pytest.approx(0.013877, abs=1e-5)
    j_table4 = np.array(PARAMS.identification.open_loop_time_constant_s) * PARAMS.back_emf_damping[[0, 3, 5]]
    assert j_table4 == pytest.approx([16.08, 0.669, 0.0164], rel=0.005)
    assert m11[1] / j_table4[0] == pytest.approx(1.0, abs=0.03)


def test_payload_adds_mass_at_the_tip():
    light = build_model(PARAMS)
    heavy = build_model(PARAMS, payload_kg=6.0)

    def total(m):
        return sum(inertia.mass for inertia in m.inertias)

    assert total(heavy) - total(light) == pytest.approx(6.0)
    with pytest.raises(ValueError):
        build_model(PARAMS, payload_kg=7.0)
