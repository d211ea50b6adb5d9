"""The ``ddarm`` command as a user meets it: each subcommand's main path run as written
(the README's First run, twice in a row in one directory; ``run-main``; ``params``), and
each mistake in an option answered in one line with exit status 2, no traceback, nothing
started."""

from __future__ import annotations

import os
import re
import shlex
from pathlib import Path

import pytest
import yaml

from ddarm_sim.runs.processes import claim_domain
from ddarm_sim.testing import processes_with, run_cli, scenario_variant

ROOT = Path(__file__).resolve().parents[1]


def first_run_commands() -> list[list[str]]:
    """The ``ddarm`` lines of the README's First run, as written (``make shell`` aside)."""
    block = re.search(r"## First run\n\n```bash\n(.*?)```", (ROOT / "README.md").read_text(), re.S).group(1)
    lines = [line.split("#", 1)[0].strip() for line in block.splitlines()]
    return [shlex.split(line)[1:] for line in lines if line.startswith("ddarm ")]


def test_the_first_run_has_the_commands_it_promises():
    verbs = [c[0] for c in first_run_commands()]
    assert verbs == ["launch", "bag", "replay", "analyze", "animate", "simulate"]


@pytest.mark.ros
@pytest.mark.slow
def test_the_readme_first_run_works_twice_in_a_row(tmp_path):
    """Run twice in one directory (a user trying again): the second run's commands find
    its own run (runs/latest), and every output lands in runs/."""
    lease = claim_domain()
    env = {**os.environ, "ROS_DOMAIN_ID": str(lease.id), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    try:
        for attempt in (1, 2):
            for args in first_run_commands():
                out = run_cli(*args, cwd=tmp_path, env=env)
                assert out.returncode == 0, (attempt, args, out.stdout[-2000:], out.stderr[-2000:])
            assert (tmp_path / "runs" / "latest").resolve().name == "step_joint_6-simulate"
    finally:
        lease.release()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs"]  # nothing beside runs/
    launched = sorted(p for p in (tmp_path / "runs").glob("step_joint_6-2*") if p.is_dir())
    assert len(launched) == 2 and all((p / "arm.gif").is_file() and (p / "report.md").is_file() for p in launched)


@pytest.mark.ros
def test_run_main_launches_records_and_analyses_the_default_scenario(tmp_path):
    out = run_cli("run-main", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    run = (tmp_path / "runs" / "latest").resolve()
    assert run.name.startswith("default-") and (run / "bag" / "metadata.yaml").is_file()
    assert (run / "report.md").is_file() and "[analyze] report" in out.stdout


def test_params_writes_the_nodes_parameters_file(tmp_path):
    out = run_cli("params", "step_joint_4", "--external", "joint_4", "--out", str(tmp_path / "p.yaml"))
    assert out.returncode == 0, out.stderr
    params = yaml.safe_load((tmp_path / "p.yaml").read_text())
    assert params["plant"]["ros__parameters"]["external_joints"] == ["joint_4"]
    assert params["servos"]["ros__parameters"]["joints"] == ["joint_1", "joint_2", "joint_3", "joint_5", "joint_6"]


def late_step(directory: Path) -> str:
    return str(
        scenario_variant(
            directory,
            "step_joint_4",
            "late",
            reference=[{"type": "step", "joint": "joint_4", "amplitude_deg": 10.0, "start_s": 5.0}],
        )
    )


MISTAKES = [
    (["launch", "step_joint_4", "--external", "joint_9"], "--external joint_9: joint_9 not a joint of the arm"),
    (["launch", "step_joint_4", "--external", "4"], "--external 4: 4 not a joint of the arm"),
    (["params", "step_joint_4", "--external", "joint_9"], "joint_9 not a joint of the arm"),
    (["launch", "step_joint_4", "--external", "joint_4,joint_4"], "a joint named twice"),
    (["launch", "step_joint_4", "--domain-id", "999"], "must be 0..232, got 999"),
    (["launch", "step_joint_4", "--domain-id", "-1"], "must be 0..232, got -1"),
    (["launch", "step_joint_4", "--domain-id", "x"], "must be an integer 0..232"),
    (["launch", "step_joint_4", "--run-dir", "/proc/nope"], "--run-dir /proc/nope: cannot write there"),
    (["simulate", "step_joint_4", "--out", "/proc/nope"], "--out /proc/nope: cannot write there"),
    (["launch", "step_joint_4", "--no-record", "--analyze"], "--analyze reads the run's bag"),
    (["launch", "step_joint_4", "--separate-servos"], "unrecognized arguments: --separate-servos"),
    (["simulate", "LATE"], "reference[0].start_s: 5 s is outside the run's [0, 0.6) s"),
    (["launch", "LATE"], "reference[0].start_s: 5 s is outside the run's [0, 0.6) s"),
]


@pytest.mark.parametrize("args,expect", MISTAKES, ids=[" ".join(a) for a, _ in MISTAKES])
def test_a_mistake_in_an_option_is_one_line_with_exit_2_and_starts_nothing(tmp_path, args, expect):
    args = [late_step(tmp_path) if a == "LATE" else a for a in args]
    out = run_cli(*args, cwd=tmp_path, timeout=120)
    assert out.returncode == 2, (out.stdout, out.stderr)
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and expect in lines[0] and "Traceback" not in out.stderr, out.stderr
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").rglob("*.log"))
    assert not processes_with(str(tmp_path))


@pytest.mark.ros
def test_set_changes_a_run_and_its_directory_keeps_the_scenario_as_run(tmp_path):
    """`--set` through the graph and in-process: the same changed run (its bag has the
    changed duration and step, as simulate's tape has), and each run directory keeps the
    effective scenario, which `ddarm analyze` then reads. (Bit identity of a launched run
    is tested with a fault timeout no loaded machine reaches: tests/test_runs.py.)"""
    import numpy as np

    from ddarm_sim.analysis.bag_tape import bag_to_tape
    from ddarm_sim.analysis.tape import Tape

    changes = ["--set", "duration_s=0.4", "--set", "reference[0].amplitude_deg=5"]
    run = tmp_path / "run"
    out = run_cli("launch", "step_joint_4", *changes, "--run-dir", str(run), "--quiet", "--analyze", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    kept = yaml.safe_load((run / "scenario.yaml").read_text())
    assert kept["duration_s"] == 0.4 and kept["reference"][0]["amplitude_deg"] == 5
    tape = bag_to_tape(run / "bag")
    assert tape.num_rows == 401 and np.degrees(tape.reference_position[-1, 3]) == pytest.approx(5.0)
    sim = run_cli("simulate", "step_joint_4", *changes, "--out", str(tmp_path / "sim"), cwd=tmp_path)
    assert sim.returncode == 0, sim.stderr
    assert yaml.safe_load((tmp_path / "sim" / "scenario.yaml").read_text()) == kept
    simulated = Tape.load(tmp_path / "sim" / "tape.npz")
    np.testing.assert_array_equal(simulated.reference_position, tape.reference_position)
    assert run_cli("analyze", str(run / "bag"), cwd=tmp_path).returncode == 0  # its scenario.yaml


def test_every_argument_of_every_subcommand_says_what_it_is():
    """`ddarm X --help` documents each positional and option (argparse prints a bare name
    for one without help)."""
    import argparse

    from ddarm_sim.cli import parser

    sub = next(a for a in parser()._actions if isinstance(a, argparse._SubParsersAction))
    bare = [
        f"{name} {action.dest}"
        for name, p in sub.choices.items()
        for action in p._actions
        if not action.help and not isinstance(action, argparse._HelpAction)
    ]
    assert not bare, bare
    assert all(p.description for p in sub.choices.values()), [n for n, p in sub.choices.items() if not p.description]
