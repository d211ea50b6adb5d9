"""The accuracy test behind the integrator's default (RK4, one step per 1 ms period).

Reference: RK4 with 16 substeps. A voltage-driven swing of the whole arm with gravity,
drives, friction off (smooth dynamics). The README quotes the errors this prints.
"""

from __future__ import annotations

import numpy as np

from ddarm_description.params import load_arm_params
from ddarm_sim.plant.plant import Plant, PlantConfig

PARAMS = load_arm_params()


def trajectory(scheme: str, substeps: int) -> np.ndarray:
    plant = Plant(
        PARAMS,
        PlantConfig(scheme=scheme, substeps=substeps, friction=False, end_stops=False),
        q0=np.array([0.2, 0.5, 0.1, 0.3, 0.2, 0.1]),
    )
    t = np.arange(2000) * 1e-3
    u = 0.3 * np.outer(np.sin(2 * np.pi * 1.5 * t), PARAMS.input_limit)
    return np.array([plant.step(uk).true_position for uk in u])


def test_default_scheme_is_accurate_to_well_below_one_encoder_count(capsys):
    ref = trajectory("rk4", 16)
    errors = {
        (s, n): np.abs(trajectory(s, n) - ref).max()
        for s, n in [("rk4", 1), ("semi_implicit_euler", 4), ("semi_implicit_euler", 16)]
    }
    with capsys.disabled():
        for (s, n), e in errors.items():
            print(f"\n  integrator {s} x{n}: max |q - q_ref| = {e:.2e} rad")
    default = PlantConfig()
    assert (default.scheme, default.substeps) == ("rk4", 1)
    assert errors[("rk4", 1)] < 1e-3 * PARAMS.encoder_step.min()
    assert errors[("rk4", 1)] < errors[("semi_implicit_euler", 16)]
