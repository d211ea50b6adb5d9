"""Parameters that are not read-only take effect when updated (``ros2 param set``); the
parameter files DDArm writes name only declared parameters."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Literal

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter

from ddarm_control.graph.topics import status_qos
from ddarm_sim.runs.node_params import check_against_declarations

pytestmark = pytest.mark.ros


def set_parameter(probe, node: str, name: str, value) -> None:
    client = probe.node.create_client(SetParameters, f"/{node}/set_parameters")
    assert probe.spin_until(lambda: client.service_is_ready(), 30)
    future = client.call_async(SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()]))
    assert probe.spin_until(lambda: future.done(), 30)
    assert future.result().results[0].successful, future.result().results[0].reason


def test_an_updated_start_up_timeout_takes_effect(ros_domain):
    """A plant without servos waits startup_timeout_s (60 s) for the first commands;
    set to 0.5 s while it waits, it gives up at once, naming the joints that never answered."""
    plant = ros_domain.start("ddarm_sim", "plant", params={"duration_s": 10.0})
    # transient local, as the plant publishes it: its "graph ready" reaches this
    # subscription once the plant's writer has matched it, so what the plant says next
    # (its "cannot start", just before it exits) is sent to it
    status = ros_domain.probe.subscribe(DiagnosticArray, "/ddarm/plant/status", status_qos())
    assert ros_domain.probe.spin_until(
        lambda: any(s.message.startswith("graph ready") for m in status for s in m.status), 60
    ), plant.log()
    ros_domain.probe.spin_for(1.0)
    assert not any("no command" in s.message for m in status for s in m.status)
    set_parameter(ros_domain.probe, "plant", "startup_timeout_s", 0.5)
    assert ros_domain.probe.spin_until(
        lambda: any(
            "cannot start" in s.message and "no command yet from joint_1, joint_2" in s.message
            for m in status
            for s in m.status
        ),
        20,
    )
    assert plant.wait(30) and plant.returncode == 1


def test_an_updated_lead_takes_effect(ros_domain):
    from builtin_interfaces.msg import Duration, Time
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    traj = ros_domain.start("ddarm_control", "trajectory")
    assert traj.wait_for_output("trajectory ready", 60), traj.log()
    status = ros_domain.probe.subscribe(DiagnosticArray, "/ddarm/trajectory/status")
    set_parameter(ros_domain.probe, "trajectory", "lead_ticks", 500)
    pub = ros_domain.probe.node.create_publisher(JointTrajectory, "/ddarm/joint_trajectory", 10)
    assert ros_domain.probe.wait_for_subscribers(pub, 1, 30)
    msg = JointTrajectory(
        joint_names=[f"joint_{i}" for i in range(1, 7)],
        points=[JointTrajectoryPoint(positions=[0.0, 0.0, 0.0, 0.05, 0.0, 0.0], time_from_start=Duration(sec=1))],
    )
    msg.header.stamp = Time(sec=2)  # "now" = tick 2000
    pub.publish(msg)
    assert ros_domain.probe.spin_until(
        lambda: any("from tick 2500 " in s.message for m in status for s in m.status), 30
    )


def test_a_misspelt_key_in_a_parameters_file_is_an_error():
    with pytest.raises(ValueError, match=r"plant name undeclared parameters \['fault_timout_s'\]"):
        check_against_declarations({"plant": {"fault_timout_s": 1.0}})
    check_against_declarations({"plant": {"fault_timeout_s": 1.0}, "servo_joint_4": {"kp": 1.0}})


def test_a_joint_s_own_damping_factor_reaches_its_servo_node(tmp_path):
    from ddarm_sim.runs.node_params import node_parameters
    from ddarm_sim.runs.scenario import find_scenario, load_scenario

    path = find_scenario("fig9_joint_1_overdamped")
    params = node_parameters(load_scenario(path), path, None)
    assert params["servo_joint_1"]["damping_factor"] == 1.1
    assert params["servo_joint_4"]["damping_factor"] == 0.95  # the controller's default


@pytest.mark.parametrize(
    "package,name,arg,said",
    [
        ("ddarm_control", "feedforward", "components:=fully", "'fully' is not one of"),
        ("ddarm_control", "feedforward", "components:=3", "of type 'INTEGER', expecting type 'STRING'"),
        ("ddarm_sim", "plant", "duration_s:=-3.0", "out of range"),
        ("ddarm_control", "servo", "joint:=joint_9", "'joint_9' is not one of"),
        # PlantConfig's fields, declared from the dataclass: its choices, types and checks
        ("ddarm_sim", "plant", "core:=fast", "'fast' is not one of ['compiled', 'python']"),
        ("ddarm_sim", "plant", "scheme:=euler", "'euler' is not one of"),
        ("ddarm_sim", "plant", "inductance_h:=[0.001,0.001]", "inductance_h needs 6 values >= 0"),
        ("ddarm_sim", "plant", "velocity_noise_sd_rad_s:=[0.1,0.1,0.1,0.1,0.1,0.1]", "needs a seed"),
        ("ddarm_sim", "plant", "locked_joints:=[joint_7]", "not among"),
    ],
)
def test_a_node_started_with_a_bad_parameter_says_which_in_one_line_and_exits_2(package, name, arg, said):
    """As a CLI refuses a bad option: the node's name, the parameter and the reason on one
    line of stderr, no traceback, exit status 2."""
    import subprocess

    from ddarm_sim.runs.processes import executable_path, graph_env, pick_domain_id

    out = subprocess.run(
        [str(executable_path(package, name)), "--ros-args", "-p", arg],
        env=graph_env(pick_domain_id()),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"[{name}] cannot start: parameter {arg.split(':=')[0]}: ")
    assert said in lines[0] and "Traceback" not in out.stdout + out.stderr


class _Mode(enum.Enum):
    SLOW = "slow"
    FAST = "fast"


@dataclass(frozen=True)
class _Inner:
    gain: float = field(default=2.0, metadata={"description": "a gain", "unit": "V/rad", "low": 0, "high": 9})


@dataclass(frozen=True)
class _Outer:
    inner: _Inner = field(default_factory=_Inner)
    mode: _Mode = field(default=_Mode.SLOW, metadata={"description": "the mode"})
    scheme: Literal["a", "b"] | None = field(default=None, metadata={"description": "a scheme"})
    sds: tuple[float, ...] | None = field(default=None, metadata={"description": "noise sds", "unit": "rad"})
    names: tuple[str, ...] = field(default=(), metadata={"description": "joints"})
    seed: int | None = field(default=None, metadata={"description": "a seed"})


def test_a_dataclass_s_fields_are_declared_as_the_parameters_its_values_fill():
    """``field_parameters`` (a node's declarations from a dataclass) names, types and
    defaults each field as ``to_parameters`` writes it; a nested dataclass's fields dotted."""
    from ddarm_control.graph.parameters import field_parameters
    from ddarm_description.strict_yaml import to_parameters

    declared = {p.name: p for p in field_parameters(_Outer, choices={"names": ("joint_1", "joint_2")})}
    full = _Outer(_Inner(3.0), _Mode.FAST, "b", (0.1,), ("joint_1",), 4)
    assert set(declared) == set(to_parameters(full))
    got = {n: (p.default, p.type, tuple(p.choices), p.unit, p.low, p.high) for n, p in declared.items()}
    assert got == {
        "inner.gain": (2.0, "", (), "V/rad", 0, 9),
        "mode": ("slow", "", ("slow", "fast"), "", None, None),
        "scheme": (None, "string", ("a", "b"), "", None, None),
        "sds": (None, "double_array", (), "rad", None, None),
        "names": ([], "string_array", ("joint_1", "joint_2"), "", None, None),
        "seed": (None, "integer", (), "", None, None),
    }
    assert all(p.read_only for p in declared.values())


def test_a_scenario_s_plant_and_servos_are_what_its_nodes_build_from_their_parameters(tmp_path):
    """The launcher's parameters (node_parameters) give the plant node and each servo node
    the PlantConfig and JointServoChoice simulate builds from the same scenario
    (runs/plan.py): every shipped scenario, and one that sets every plant and servo choice
    a scenario has."""
    from ddarm_control.controller import JointServoChoice
    from ddarm_control.graph.parameters import config_from
    from ddarm_sim.plant.config import PlantConfig
    from ddarm_sim.runs.node_params import node_parameters
    from ddarm_sim.runs.plan import run_plan
    from ddarm_sim.runs.scenario import load_scenario, scenario_dir
    from ddarm_sim.testing import scenario_variant

    paths = sorted(scenario_dir().glob("*.yaml"))
    assert len(paths) > 10
    every = scenario_variant(
        tmp_path,
        "fig9_joint_1_overdamped",
        plant={
            "payload_kg": 2.5,
            "gravity": False,
            "friction": False,
            "locked_joints": ["joint_2", "joint_5"],
            "seed": 11,
            "velocity_noise_sd_deg_s": [0.1, 0.2, 0.3, 0.0, 0.0, 0.4],
            "torque_noise_sd_nm": [0.5, 0.0, 0.0, 0.0, 0.0, 0.01],
            "core": "python",
        },
        controller={
            "damping_factor": 0.9,
            "design_configuration_deg": [0.0, 30.0, 0.0, 10.0, 0.0, 0.0],
            "joints": {
                "joint_1": {"damping_factor": 1.1},
                "joint_3": {"kp_v_per_rad": 120.0, "kv_v_s_per_rad": 3.5, "brake": False},
                "joint_6": {"lag_compensator": True},
            },
        },
        feedforward={"components": "full", "payload_kg": 1.5},
    )
    for path in [*paths, every]:
        s = load_scenario(path)
        params, plan = node_parameters(s, path, None, layout="separate"), run_plan(s)
        assert config_from(PlantConfig, params["plant"], control_period_s=s.period_s) == plan.plant, path.name
        for joint in s.servo_joints:
            assert config_from(JointServoChoice, params[f"servo_{joint}"]) == plan.servos[joint], (path.name, joint)
    assert plan.plant != PlantConfig(control_period_s=s.period_s, core=plan.plant.core)  # the variant sets them
