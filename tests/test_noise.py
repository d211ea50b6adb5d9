"""Seeded noise keeps "same bits": a noisy scenario gives identical tapes in-process and
through the graph in every layout (one process, the servos composed, one process each); and the noise is real
(the configured spread, different between seeds)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from ddarm_description.params import load_arm_params
from ddarm_sim.plant.plant import Plant, PlantConfig
from ddarm_sim.runs.launch import Launcher
from ddarm_sim.testing import SAME_BITS, assert_same_bits

NOISY = {
    "name": "noisy_step",
    "description": "a step of joint 4 with seeded noise",
    "duration_s": 0.6,
    "initial_position_deg": [0.0, 45.0, 0.0, 0.0, 0.0, 0.0],
    "reference": [{"type": "step", "joint": "joint_4", "amplitude_deg": 10.0, "start_s": 0.05}],
    "feedforward": {"components": "gravity"},
    "plant": {"seed": 7, "velocity_noise_sd_deg_s": [1.0] * 6, "torque_noise_sd_nm": [0.01] * 6},
}


def write(tmp_path, **plant) -> str:
    path = tmp_path / "noisy.yaml"
    path.write_text(yaml.safe_dump({**NOISY, "plant": {**NOISY["plant"], **plant}}))
    return str(path)


@pytest.mark.ros
@pytest.mark.parametrize("layout", ["container", "composed", "separate"])
def test_a_seeded_noisy_run_is_bit_identical_in_every_layout(tmp_path, layout):
    path = write(tmp_path)
    result = Launcher(path, tmp_path / "run", layout=layout, quiet=True, node_params=SAME_BITS).run()
    assert result.exit_code == 0
    assert_same_bits(result.bag, path)


def test_measuring_again_draws_nothing():
    """A re-sent tick is the same reading: measure() has no side effect."""
    cfg = PlantConfig(seed=3, velocity_noise_sd_rad_s=(0.01,) * 6, position_noise_sd_rad=(1e-3,) * 6)
    plant = Plant(load_arm_params(), cfg)
    a, b = plant.measure(), plant.measure()
    assert np.array_equal(a.velocity, b.velocity) and np.array_equal(a.position, b.position)


def test_zero_noise_is_no_noise_however_it_is_written():
    zeros = PlantConfig(seed=7, velocity_noise_sd_rad_s=(0.0,) * 6, torque_noise_sd_nm=(0.0,) * 6)
    assert zeros == PlantConfig(seed=7)
    with pytest.raises(ValueError, match="needs a seed"):
        PlantConfig(velocity_noise_sd_rad_s=(0.1,) * 6)


def test_velocity_noise_has_the_configured_spread_and_depends_on_the_seed():
    """Velocity quantization off and the arm at rest (gravity and friction off): the
    reading is the noise alone; its SD matches the configuration within sampling error
    (n = 6 x 2000: +-3 % at 3 sigma), and another seed gives other numbers."""
    sd = math.radians(2.0)

    def readings(seed: int) -> np.ndarray:
        plant = Plant(
            load_arm_params(),
            PlantConfig(
                seed=seed, velocity_noise_sd_rad_s=(sd,) * 6, gravity=False, friction=False, velocity_quantization=False
            ),
        )
        return np.array([plant.step(np.zeros(6)).velocity for _ in range(2000)])

    a, b = readings(1), readings(2)
    assert np.std(a) == pytest.approx(sd, rel=0.03) and abs(np.mean(a)) < 3 * sd / math.sqrt(a.size)
    assert not np.array_equal(a, b) and np.std(b) == pytest.approx(sd, rel=0.03)
