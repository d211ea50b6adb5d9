"""What each part of a run is built from (``RunPlan``), made once from a scenario by
``run_plan``: ``simulate`` builds its plant and its servos from it, and the launcher writes
it as the nodes' parameters (runs/node_params.py, through strict_yaml.to_parameters),
from which each node builds the same objects (strict_yaml.from_parameters). ROS-free.

The reference is not in it: the trajectory node reads the scenario file's reference keys
itself (a list of segments is no ROS 2 parameter), with the same ``ReferenceSpec`` the
scenario's loader uses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ddarm_control.controller import JointServoChoice
from ddarm_description.params import load_arm_params
from ddarm_sim.plant.config import PlantConfig
from ddarm_sim.plant.disturbance import Disturbance
from ddarm_sim.runs.scenario import Scenario


@dataclass(frozen=True)
class RunPlan:
    plant: PlantConfig
    #: every joint's servo as the paper's servo would drive it (the nodes run those of
    #: ``Scenario.servo_joints``; the others are the scenario's controllers' or external)
    servos: dict[str, JointServoChoice]
    #: the scenario's disturbance and the tick it starts at (None: none)
    disturbance: tuple[int, Disturbance] | None


def run_plan(s: Scenario) -> RunPlan:
    vel_noise = s.plant.velocity_noise_sd_deg_s
    plant = PlantConfig(
        control_period_s=s.period_s,
        payload_kg=s.plant.payload_kg,
        gravity=s.plant.gravity,
        friction=s.plant.friction,
        locked_joints=s.plant.locked_joints,
        seed=s.plant.seed,
        velocity_noise_sd_rad_s=tuple(math.radians(x) for x in vel_noise) if vel_noise else None,
        torque_noise_sd_nm=s.plant.torque_noise_sd_nm,
        core=s.plant.core,
    )
    servos = {
        j: JointServoChoice.of(s.controller, j, s.q_design, s.feedforward.payload_kg)
        for j in load_arm_params().joint_names
    }
    d = s.disturbance
    disturbance = (
        None
        if d is None
        else (int(round(d.start_s * 1e9 / s.period_ns)), Disturbance(d.frame, d.point_m, d.force_n, d.joint_torque_nm))
    )
    return RunPlan(plant, servos, disturbance)
