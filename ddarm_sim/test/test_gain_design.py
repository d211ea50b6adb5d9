"""The gains, measured on the simulated arm the way 3.4 / 5.1-5.2 describe, not restated:
the time constant under velocity feedback against Table 4's, and the damping factor read
off a step response's overshoot against the one designed for."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ddarm_control.controller import ControllerSpec, servo_config
from ddarm_control.servo import ServoLaw, ServoState
from ddarm_description.params import load_arm_params
from ddarm_sim.plant.plant import Plant, PlantConfig

PARAMS = load_arm_params()
Q = np.radians([0.0, 45.0, 0.0, 0.0, 0.0, 0.0])  # Table 4's configuration (data file)
TABLE_4 = dict(zip(PARAMS.identification.joints, PARAMS.identification.feedback_time_constant_s))


def single_link(joint: str) -> Plant:
    """One joint free (3.4's single-link tests), no gravity or friction, true speed."""
    locked = tuple(n for n in PARAMS.joint_names if n != joint)
    return Plant(
        PARAMS,
        PlantConfig(gravity=False, friction=False, end_stops=False, locked_joints=locked, velocity_quantization=False),
        Q,
    )


@pytest.mark.parametrize("joint", ["joint_1", "joint_4", "joint_6"])
def test_velocity_feedback_gives_table_4s_time_constant(joint):
    """Velocity feedback alone (Kp = 0) and a small input step: the speed rises as
    1 - exp(-t/tau); tau read at 63.2 % of the final speed is Table 4's (within the 1 ms
    sampling's share, 5 %)."""
    i = PARAMS.index(joint)
    kv = servo_config(PARAMS, ControllerSpec(), joint, Q).kv
    plant, u = single_link(joint), np.zeros(6)
    m = plant.measure()
    speed = []
    for _ in range(int(10 * TABLE_4[joint] / 1e-3)):
        u[i] = 0.05 * PARAMS.input_limit[i] - kv * m.velocity[i]
        m = plant.step(u)
        speed.append(m.true_velocity[i])
    speed = np.array(speed)
    tau = (np.argmax(speed >= (1 - math.exp(-1)) * speed[-1]) + 1) * 1e-3
    assert tau == pytest.approx(TABLE_4[joint], rel=0.05)


@pytest.mark.parametrize("joint", ["joint_1", "joint_4", "joint_6"])
def test_position_gain_gives_the_designed_damping(joint):
    """Designed for zeta = 0.5 (so the overshoot is large enough to read), a small step's
    overshoot gives zeta back through M_p = exp(-pi z / sqrt(1 - z^2))."""
    i = PARAMS.index(joint)
    law = ServoLaw(servo_config(PARAMS, ControllerSpec(damping_factor=0.5, joints={}), joint, Q))
    plant, u, state = single_link(joint), np.zeros(6), ServoState()
    m = plant.measure()
    step = math.radians(1.0)
    pos = []
    for _ in range(4000):
        state, out = law.step(state, Q[i] + step, m.position[i], m.velocity[i], 0.0, 1e-3)
        u[i] = out.voltage
        m = plant.step(u)
        pos.append(m.true_position[i] - Q[i])
    pos = np.array(pos)
    overshoot = (pos.max() - pos[-1]) / pos[-1]
    zeta = -math.log(overshoot) / math.sqrt(math.pi**2 + math.log(overshoot) ** 2)
    assert zeta == pytest.approx(0.5, abs=0.05)
