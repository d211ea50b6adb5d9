"""Foundation: executables found as `ros2 run` finds them and start; ddarm_msgs
between two processes; the ROS-free core imports no ROS; the build writes the
bytecode a node start reads."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from ddarm_sim.testing import executable_path

ROOT = Path(__file__).resolve().parents[1]
EXECUTABLES = [
    ("ddarm_description", "generate_urdf", None),
    ("ddarm_sim", "plant", "plant ready"),
    ("ddarm_sim", "recorder", "recorder ready"),
    ("ddarm_control", "servo", "servo joint_1 ready"),
    ("ddarm_control", "servos", "servo joint_6 ready"),
    ("ddarm_control", "feedforward", "feedforward ready"),
    ("ddarm_control", "trajectory", "trajectory ready"),
    ("ddarm_sim", "ddarm", None),
    ("ddarm_sim", "state_publisher", "state publisher ready"),
    ("ddarm_control", "example_controller", "PD controller of"),
    ("ddarm_sim", "container", "[container]: container:"),
]


@pytest.mark.ros
@pytest.mark.parametrize("package,name,ready", EXECUTABLES, ids=lambda x: str(x))
def test_installed_executable_is_found_like_ros2_run_and_starts(ros_domain, tmp_path, package, name, ready):
    path = executable_path(package, name)
    assert path.parent == Path(path.parents[2]) / "lib" / package
    if ready is None:
        out = subprocess.run([str(path), "--help"], capture_output=True, text=True, timeout=120)
        assert out.returncode == 0 and "usage" in out.stdout.lower()
        return
    params = {"output": str(tmp_path / "bag")} if name in ("recorder", "container") else None
    proc = ros_domain.start(package, name, params=params)
    assert proc.wait_for_output(ready, timeout=120), proc.log()
    assert proc.stop() == 0, proc.log()  # SIGINT at once: a clean exit


@pytest.mark.ros
def test_ddarm_msgs_round_trip_between_two_processes(ros_domain, tmp_path):
    from ddarm_control.graph.topics import event_qos
    from ddarm_msgs.msg import JointCommand

    script = tmp_path / "talker.py"
    script.write_text(
        "import rclpy, time\nfrom ddarm_msgs.msg import JointCommand\nrclpy.init()\n"
        "n = rclpy.create_node('talker')\np = n.create_publisher(JointCommand, '/roundtrip', 10)\n"
        "for k in range(400):\n"
        "    m = JointCommand(joint_name='joint_4', tick=k, voltage=k * 0.5)\n"
        "    m.header.stamp.sec = k\n    p.publish(m)\n    rclpy.spin_once(n, timeout_sec=0.02)\n"
        "rclpy.shutdown()\n"
    )
    got = ros_domain.probe.subscribe(JointCommand, "/roundtrip", event_qos())
    talker = ros_domain.start_argv([sys.executable, str(script)], "talker")
    assert ros_domain.probe.spin_until(lambda: len(got) >= 5, 60), talker.log()
    m = got[-1]
    assert m.joint_name == "joint_4" and m.voltage == m.tick * 0.5 and m.header.stamp.sec == m.tick


SIM = ROOT / "ddarm_sim" / "ddarm_sim"
#: the ROS-free cores: every folder of the physics, the analysis and the experiments,
#: and the runs' pure modules (launch, replay and the test fixture talk ROS)
CORE = [
    ROOT / "ddarm_description" / "ddarm_description",
    SIM / "plant",
    SIM / "analysis",
    SIM / "recording",
    SIM / "experiments",
    SIM / "stepping",
    *[SIM / "runs" / f"{m}.py" for m in ("scenario", "simulate", "processes")],
    *[p for p in (ROOT / "ddarm_control" / "ddarm_control").glob("*.py")],
    ROOT / "ddarm_control" / "ddarm_control" / "controllers",
    ROOT / "ddarm_control" / "ddarm_control" / "trajectories",
    ROOT / "ddarm_control" / "ddarm_control" / "graph" / "announce.py",
]
ROS = {
    "rclpy",
    "sensor_msgs",
    "std_msgs",
    "ddarm_msgs",
    "trajectory_msgs",
    "diagnostic_msgs",
    "rosgraph_msgs",
    "builtin_interfaces",
    "rcl_interfaces",
}


def test_the_core_imports_no_ros():
    files = [f for p in CORE for f in (p.glob("*.py") if p.is_dir() else [p])]
    assert all(p.exists() for p in CORE) and len(files) > 30
    for f in files:
        for node in ast.walk(ast.parse(f.read_text())):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module or ""]
                if isinstance(node, ast.ImportFrom)
                else []
            )
            for n in names:
                assert n.split(".")[0] not in ROS, f"{f.relative_to(ROOT)} imports {n}"


@pytest.mark.parametrize("name", ["parameters", "gains", "steps", "bench"])
def test_documented_tables_are_generated_from_the_code(name):
    """Each table of ros2_ws/tools/doc_tables.py is the one in its doc (make doc-tables;
    bench: from the rows in tests/bench/bench.json, make doc-bench-table)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("doc_tables", ROOT / "ros2_ws/tools/doc_tables.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    assert tool.documented(name) == tool.TABLES[name][1](), "run: make doc-tables"


def test_localhost_only_discovery_is_the_default_of_every_entry_point(tmp_path):
    import os
    import subprocess
    from pathlib import Path

    from ddarm_sim.runs.launch import Launcher
    from ddarm_sim.runs.processes import localhost_profile
    from ddarm_sim.runs.scenario import find_scenario
    from ddarm_sim.testing import graph_env

    # Fast DDS: the loopback-only profile (UDP on 127.0.0.1, no shared memory), which
    # rmw_fastrtps applies as is in its SYSTEM_DEFAULT range; another RMW: ROS's LOCALHOST
    for env in (Launcher(find_scenario("default"), tmp_path / "a").env, graph_env(5)):
        assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
        assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(localhost_profile())
        profile = localhost_profile().read_text()
        assert "<address>127.0.0.1</address>" in profile and "<useBuiltinTransports>false" in profile
    os.environ["RMW_IMPLEMENTATION"], saved = "rmw_cyclonedds_cpp", os.environ.get("RMW_IMPLEMENTATION")
    try:
        assert graph_env(5)["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    finally:
        if saved is None:
            del os.environ["RMW_IMPLEMENTATION"]
        else:
            os.environ["RMW_IMPLEMENTATION"] = saved
    assert (
        Launcher(find_scenario("default"), tmp_path / "b", localhost_only=False).env["ROS_AUTOMATIC_DISCOVERY_RANGE"]
        == "SUBNET"
    )
    root = Path(__file__).resolve().parents[1]
    env = {k: v for k, v in os.environ.items() if k != "ROS_AUTOMATIC_DISCOVERY_RANGE"}
    out = subprocess.run(
        ["bash", "-c", "source ros2_ws/env.sh >/dev/null && echo $ROS_AUTOMATIC_DISCOVERY_RANGE"],
        cwd=root,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    ).stdout.strip()
    assert out == "LOCALHOST"
    from ddarm_sim.cli import parser

    assert not parser().parse_args(["launch", "default"]).network  # opening it is explicit
    assert parser().parse_args(["launch", "default", "--network"]).network


def test_a_localhost_profile_of_your_own_replaces_the_project_s(tmp_path, monkeypatch):
    """$DDARM_LOCALHOST_PROFILE names the Fast DDS profile a launched localhost graph and
    the test fixture's processes get (tests/test_faults.py's short lease depends on it)."""
    from ddarm_sim.runs.launch import Launcher
    from ddarm_sim.runs.processes import LOCALHOST_PROFILE_ENV, localhost_profile
    from ddarm_sim.runs.scenario import find_scenario
    from ddarm_sim.testing import graph_env

    own = tmp_path / "mine.xml"
    own.write_text(localhost_profile().read_text())
    monkeypatch.setenv(LOCALHOST_PROFILE_ENV, str(own))
    for env in (Launcher(find_scenario("default"), tmp_path / "a").env, graph_env(5)):
        assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(own)
        assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"


def test_the_build_writes_the_bytecode_a_node_start_reads_even_where_it_is_not_written(tmp_path):
    """`make build`'s ros2_ws/tools/compile_bytecode.py, under PYTHONDONTWRITEBYTECODE=1,
    writes the .pyc of DDArm's node modules and of what they import lazily (scipy's
    interpolation, through the trajectories' warm-up), here into a cache of its own."""
    import os

    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1", PYTHONPYCACHEPREFIX=str(tmp_path))
    tool = ROOT / "ros2_ws" / "tools" / "compile_bytecode.py"
    out = subprocess.run([sys.executable, str(tool)], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and "not imported" not in out.stdout, out.stdout + out.stderr
    written = {p.name.split(".")[0] for p in tmp_path.rglob("*.pyc")}
    assert {"container_node", "servo_node", "recorder_node", "_bsplines"} <= written, sorted(written)[:20]
