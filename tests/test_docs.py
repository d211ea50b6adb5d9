"""The docs' examples run as written: every ```python block of README.md and of
ddarm_sim/README.md is taken verbatim from the file and run (a test module among them
runs under pytest in a directory of its own, as a user's would), and README.md's First
run commands one after the other in a directory of a user's."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", ROOT / "ddarm_sim" / "README.md"]


def blocks() -> list[tuple[str, int, str]]:
    out = []
    for doc in DOCS:
        for k, code in enumerate(re.findall(r"```python\n(.*?)```", doc.read_text(), re.S)):
            out.append((doc.relative_to(ROOT).as_posix(), k, code))
    return out


BLOCKS = blocks()


def test_the_docs_have_examples():
    assert len(BLOCKS) >= 3


@pytest.mark.ros
@pytest.mark.parametrize("doc,k,code", BLOCKS, ids=[f"{d}#{k}" for d, k, _ in BLOCKS])
def test_example_runs_as_written(doc, k, code, tmp_path):
    env = dict(os.environ)
    graph = None
    if "needs a running graph" in code:  # e.g. the trajectory sender: beside `ddarm launch hold`
        from ddarm_sim.runs.processes import GraphProcess, graph_env, pick_domain_id

        env = graph_env(pick_domain_id())
        graph = GraphProcess(
            [
                sys.executable,
                "-m",
                "ddarm_sim.cli",
                "launch",
                "hold",
                "--run-dir",
                str(tmp_path / "run"),
                "--domain-id",
                env["ROS_DOMAIN_ID"],
            ],
            env,
            tmp_path / "launch.log",
            "launch",
        )
        assert graph.wait_for_output("[launch] simulated", timeout=180), graph.log()[-3000:]
    if "def test_" in code:  # a user's test module: run it with pytest, from its own directory
        (tmp_path / "test_example.py").write_text(code)
        argv = [
            sys.executable,
            "-m",
            "pytest",
            "-q",
            "-p",
            "no:cacheprovider",
            "--rootdir",
            str(tmp_path),
            "-c",
            os.devnull,
            str(tmp_path / "test_example.py"),
        ]
    else:
        (tmp_path / "example.py").write_text(code)
        argv = [sys.executable, str(tmp_path / "example.py")]
    try:
        out = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    finally:
        if graph is not None:
            graph.stop()
    assert out.returncode == 0, f"{doc} example {k}:\n{out.stdout[-3000:]}\n{out.stderr[-3000:]}"


def test_own_controller_s_options_argument_reaches_the_node_as_written(tmp_path):
    """ddarm_control/OWN_CONTROLLER.md's `-p options:=...` for the controller node, as
    written there: rcl parses it into the JSON string the node reads (a bare JSON object
    is a YAML map to rcl, which it refuses before the node exists). The options are then
    the class's: computed_torque takes damping_factor, so the node starts; an option the
    class lacks would be named."""
    import shlex

    from ddarm_sim.runs.processes import GraphProcess, executable_path, graph_env, pick_domain_id

    text = (ROOT / "ddarm_control" / "OWN_CONTROLLER.md").read_text()
    command = re.search(r"`(ros2 run ddarm_control controller --ros-args .*?)`", text.replace("\n", " "), re.S).group(1)
    documented = next(a for a in shlex.split(command) if a.startswith("options:="))
    argv = [
        str(executable_path("ddarm_control", "controller")),
        "--ros-args",
        "-p",
        "class_path:=computed_torque",
        "-p",
        "joints:=[joint_4]",
        "-p",
        documented.replace('"kp": 50.0', '"damping_factor": 0.9'),
    ]
    proc = GraphProcess(argv, graph_env(pick_domain_id()), tmp_path / "controller.log", "controller")
    try:
        assert proc.wait_for_output("ready for joint_4", timeout=60), proc.log()
    finally:
        proc.stop()


def first_run_commands() -> list[str]:
    """The `ddarm` lines of README.md's "First run" block, comments cut."""
    text = (ROOT / "README.md").read_text()
    block = re.search(r"## First run\n+```bash\n(.*?)```", text, re.S)
    assert block, "README.md has no First run block"
    lines = [line.split("#")[0].strip() for line in block.group(1).splitlines()]
    return [line for line in lines if line.startswith("ddarm ")]


@pytest.mark.ros
def test_the_first_run_commands_run_as_written(tmp_path):
    """README.md's First run, each `ddarm` line as written, in a directory of a user's."""
    import shlex

    from ddarm_sim.runs.processes import graph_env, pick_domain_id

    commands = first_run_commands()
    assert len(commands) >= 5 and commands[0].startswith("ddarm launch")
    env = graph_env(pick_domain_id())
    for line in commands:
        argv = [sys.executable, "-m", "ddarm_sim.cli", *shlex.split(line)[1:]]
        out = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
        assert out.returncode == 0, f"`{line}`:\n{out.stdout[-3000:]}\n{out.stderr[-3000:]}"
    # the animation is in the launched run's directory (the later `ddarm simulate` made a newer one)
    gifs = list((tmp_path / "runs").glob("*/arm.gif"))
    assert len(gifs) == 1 and gifs[0].stat().st_size > 0 and (gifs[0].parent / "bag").is_dir()
