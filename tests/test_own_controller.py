"""Your own controller in the graph (ddarm_control/OWN_CONTROLLER.md): ``ddarm launch
--external`` leaves joints to a node the launcher does not start, the plant holds tick 0
until it answers, every tick of its commands is applied and recorded; the shipped example
controller (examples/pd_controller.py) is such a node."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray

from ddarm_description.params import load_arm_params
from ddarm_msgs.msg import JointCommand
from ddarm_sim.recording.bag import read_messages
from ddarm_sim.runs.processes import GraphProcess, claim_domain, executable_path, graph_env
from ddarm_sim.testing import processes_with, scenario_variant

pytestmark = pytest.mark.ros

ARM = load_arm_params()


class Run:
    """``ddarm launch`` as a user runs it (a process), so a controller can be started beside it."""

    def __init__(self, tmp_path: Path, scenario: str = "step_joint_4", *args: str) -> None:
        self.lease = claim_domain()
        self.dir = tmp_path / "run"
        self.bag = self.dir / "bag"
        self.out = tmp_path / "launch.log"
        self.argv = [
            sys.executable,
            "-m",
            "ddarm_sim.cli",
            "launch",
            scenario,
            "--run-dir",
            str(self.dir),
            "--domain-id",
            str(self.lease.id),
            "--quiet",
            *args,
        ]
        self.proc: subprocess.Popen | None = None

    def start(self) -> Run:
        self.proc = subprocess.Popen(self.argv, stdout=open(self.out, "wb"), stderr=subprocess.STDOUT)
        return self

    def controller(self, joints: list[str], kp: list[float], kv: list[float], name: str = "controller") -> GraphProcess:
        argv = [
            str(executable_path("ddarm_control", "example_controller")),
            "--ros-args",
            "-p",
            f"joints:=[{','.join(joints)}]",
            "-p",
            f"kp:={kp}",
            "-p",
            f"kv:={kv}",
        ]
        return GraphProcess(argv, graph_env(self.lease.id), self.out.parent / f"{name}.log", name)

    def text(self) -> str:
        return self.out.read_text(errors="replace") if self.out.exists() else ""

    def wait_for_output(self, text: str, timeout: float = 60.0) -> None:
        deadline = time.monotonic() + timeout
        while text not in self.text():
            assert time.monotonic() < deadline and self.proc.poll() is None, self.text()
            time.sleep(0.1)

    def join(self, timeout: float = 240.0) -> int:
        try:
            return self.proc.wait(timeout)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
            self.lease.release()

    def join_with_controller(self, joints: list[str], kp: list[float], kv: list[float]) -> int:
        """The example controller of ``joints`` started now, the launch's exit status once
        it ends (the controller stopped then)."""
        ctl = self.controller(joints, kp, kv)
        try:
            return self.join()
        finally:
            ctl.stop()


def commands_and_drive(bag: Path, joint: str) -> tuple[dict[int, JointCommand], dict[int, object]]:
    commands = {int(m.tick): m for _, _, m in read_messages(bag, {f"/ddarm/{joint}/command"})}
    drive = {}
    for _, _, m in read_messages(bag, {"/ddarm/drive_state"}):
        drive[round((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) / 1e6)] = m
    return commands, drive


def assert_applied_every_tick(bag: Path, joint: str, n_ticks: int) -> None:
    """Each tick k's command is the voltage the plant applied over [t_k, t_k+1) (its
    DriveState at k+1), within the amplifier's input limit; no tick faulted."""
    commands, drive = commands_and_drive(bag, joint)
    j = ARM.joint_names.index(joint)
    assert set(range(n_ticks)) <= set(commands), f"{joint}: ticks missing from the bag"
    limit = ARM.input_limit[j]
    for k in range(n_ticks):
        after = drive[k + 1]
        assert after.voltage[j] == float(np.clip(commands[k].voltage, -limit, limit)), k
        assert not after.faulted[j], f"{joint} faulted at tick {k}"


@pytest.mark.parametrize("layout", ["composed", "container"])
def test_a_controller_started_after_the_launch_controls_its_joint_every_tick_applied_and_recorded(tmp_path, layout):
    run = Run(tmp_path, "step_joint_4", "--external", "joint_4", "--layout", layout).start()
    run.wait_for_output("waiting for your controller of joint_4")
    run.wait_for_output("holding tick 0")  # the plant says what it waits for
    # DDArm's servos of the other joints run (in the container: beside the plant)
    assert processes_with(str(run.dir), "servos" if layout == "composed" else "container")
    code = run.join_with_controller(["joint_4"], [60.0], [4.0])
    assert code == 0, run.text()
    assert "[launch] recorder: every tick 0..600" in run.text(), run.text()
    assert_applied_every_tick(run.bag, "joint_4", 600)
    # the PD law follows the 10 deg step of joint 4 (reference_id: the scenario's reference)
    commands, _ = commands_and_drive(run.bag, "joint_4")
    assert all(c.reference_id == commands[0].reference_id > 0 for c in commands.values())
    errors = np.degrees([commands[k].error for k in range(600)])
    assert abs(errors[-1]) < 3.0 < np.abs(errors).max()


def test_on_the_wall_clock_the_container_applies_and_records_the_commands_of_a_controller_outside(tmp_path):
    """``--realtime`` (the container): the plant takes the controller's commands at its
    period and the recorder's copies share that take; every voltage the plant applied to
    joint 4 is a command the bag holds, and the bag holds the commands of the whole run."""
    run = Run(tmp_path, "step_joint_4", "--realtime", "--external", "joint_4").start()
    run.wait_for_output("waiting for your controller of joint_4")
    code = run.join_with_controller(["joint_4"], [60.0], [4.0])
    assert code == 0, run.text()
    commands, drive = commands_and_drive(run.bag, "joint_4")
    j = ARM.joint_names.index("joint_4")
    limit = ARM.input_limit[j]
    sent = {float(np.clip(c.voltage, -limit, limit)) for c in commands.values()}
    applied = [m.voltage[j] for m in drive.values() if not m.faulted[j]]
    assert len(applied) > 300 and set(applied) <= sent  # the plant's commands, each recorded
    assert min(commands) < 100 and max(commands) > 500  # from the start to the end of the run


def test_a_multi_joint_controller_started_first_runs_with_one_process_per_servo(tmp_path):
    run = Run(tmp_path, "step_joint_4", "--external", "joint_4,joint_6", "--layout", "separate")
    ctl = run.controller(["joint_4", "joint_6"], [60.0, 6.0], [4.0, 0.3])
    try:
        assert ctl.wait_for_output("PD controller of", 60), ctl.log()
        run.start()
        run.wait_for_output("[launch] recorder:", 240)
        code = run.join()
    finally:
        ctl.stop()
    assert code == 0, run.text()
    logs = {p.stem for p in (run.dir / "logs").glob("*.log")}
    assert {"servo_joint_1", "servo_joint_5"} <= logs and not {"servo_joint_4", "servo_joint_6"} & logs
    for joint in ("joint_4", "joint_6"):
        assert_applied_every_tick(run.bag, joint, 600)


def test_an_external_joint_that_never_answers_fails_the_start_naming_it(tmp_path):
    run = Run(tmp_path, "step_joint_4", "--external", "joint_6", "--startup-timeout", "3", "--no-record").start()
    code = run.join()
    text = run.text()
    assert code == 1 and "node plant died" in text, text
    # joint_6 named as the external one; on a loaded machine the launch's own servos may not
    # have answered within the 3 s either, and are named before it
    assert "cannot start" in text and re.search(r"no command yet from (joint_\d, )*joint_6 \(external", text), text


def test_a_second_publisher_on_a_joint_s_command_topic_is_named(ros_domain):
    ros_domain.start("ddarm_sim", "plant", params={"duration_s": 10.0})
    status = ros_domain.probe.subscribe(DiagnosticArray, "/ddarm/plant/status")
    node = ros_domain.probe.node
    one = node.create_publisher(JointCommand, "/ddarm/joint_4/command", 10)
    assert ros_domain.probe.spin_until(lambda: one.get_subscription_count() > 0, 60)
    ros_domain.probe.spin_for(2.0)
    assert not any("publishers on" in s.message for m in status for s in m.status)
    other = node.create_publisher(JointCommand, "/ddarm/joint_4/command", 10)  # noqa: F841 (kept alive)
    assert ros_domain.probe.spin_until(
        lambda: any("2 publishers on /ddarm/joint_4/command" in s.message for m in status for s in m.status), 30
    )


def test_realtime_from_the_launcher_reports_how_fresh_the_commands_were(tmp_path):
    run = Run(tmp_path, "step_joint_4", "--realtime").start()
    code = run.join()
    text = run.text()
    assert code == 0, text
    # no --layout: the container, realtime's default (runs/node_params.py, default_layout)
    assert (run.dir / "logs" / "container.log").is_file() and not (run.dir / "logs" / "plant.log").exists()
    line = next(x for x in text.splitlines() if x.startswith("[launch] plant: finished at tick 600"))
    counts = re.search(r"fresh (\d+), stale (\d+), missing (\d+)", line)
    assert counts, line
    fresh, stale, missing = map(int, counts.groups())
    assert fresh > 0 and fresh + stale + missing <= 6 * 600  # joint-ticks after the start
    ages = re.search(r"command age p50 ([\d.]+) ms, p99 ([\d.]+) ms", line)
    assert ages and 0 < float(ages.group(1)) <= float(ages.group(2)), line
    # the recorder accounts for the plant's own per-tick topics; a command answers the
    # state its servo got, not every tick, so a realtime run's commands are not counted
    # missing (the freshness line above says how many ticks had one)
    coverage = next(x for x in text.splitlines() if x.startswith("[launch] recorder:"))
    assert "MISSING" not in coverage and "of 4 per-tick topics" in coverage, coverage


def test_a_controller_that_dies_mid_run_is_faulted_and_the_run_completes(tmp_path):
    """Handled as a dead servo is: its joint gets u = 0 after the fault timeout, the
    plant says so, the scenario completes and the launcher (which does not own the
    controller) exits 0."""
    path = scenario_variant(tmp_path, "step_joint_4", "long_step", name="long_step", duration_s=2.0)
    run = Run(tmp_path, str(path), "--external", "joint_4").start()
    ctl = run.controller(["joint_4"], [60.0], [4.0])
    try:
        run.wait_for_output("simulated 1", 120)
        ctl.signal(signal.SIGKILL)
        code = run.join()
    finally:
        ctl.stop()
    assert code == 0, run.text()
    plant_log = (run.dir / "logs" / "plant.log").read_text()
    # joint_4 is named among the silent joints (the others answer once the plant runs again)
    assert re.search(r"no command from [^\n]*\bjoint_4\b[^\n]*applying u = 0", plant_log), plant_log
    _, drive = commands_and_drive(run.bag, "joint_4")
    assert drive[2000].faulted[3] and not drive[500].faulted[3]  # killed at 1 s, faulted at the end
