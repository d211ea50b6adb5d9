"""``ddarm launch`` and ``ddarm record`` as processes: no process outlives them, however
they end (SIGINT, SIGTERM, SIGHUP, SIGKILL), the bag is closed, the exit status says
why; a failing plant step ends the run naming the plant; the launcher follows a run on
the nodes' latched statuses, whatever their logs print."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from ddarm_sim.recording import bag as bagmod
from ddarm_sim.runs.launch import Launcher
from ddarm_sim.runs.processes import pick_domain_id
from ddarm_sim.testing import processes_with

pytestmark = pytest.mark.ros

LONG = {
    "name": "long_hold",
    "description": "a long run to interrupt",
    "duration_s": 600.0,
    "initial_position_deg": [0.0, 45.0, 0.0, 0.0, 0.0, 0.0],
}


def scenario(tmp_path: Path, **changes) -> Path:
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump({**LONG, **changes}))
    return path


def ddarm(args: list[str], out: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "ddarm_sim.cli", *args],
        stdout=open(out, "wb"),
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )


def wait_for(path: Path, text: str, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while text not in path.read_text(errors="replace"):
        assert time.monotonic() < deadline, path.read_text(errors="replace")[-3000:]
        time.sleep(0.1)


def command_lines(pids: list[int]) -> dict[int, str]:
    """What each process is (its command line), to name a survivor."""
    out = {}
    for pid in pids:
        try:
            out[pid] = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()[-300:]
        except OSError:
            out[pid] = "(gone)"
    return out


def none_left(text: str, timeout: float = 30.0) -> list[int]:
    """The processes still running with ``text`` in their command line after ``timeout``."""
    deadline = time.monotonic() + timeout
    while processes_with(text) and time.monotonic() < deadline:
        time.sleep(0.2)
    return processes_with(text)


@pytest.mark.parametrize(
    "sig,code",
    [(signal.SIGTERM, 143), (signal.SIGHUP, 129), (signal.SIGKILL, -9)],
    ids=["SIGTERM", "SIGHUP", "SIGKILL"],
)
def test_launch_ended_by_a_signal_leaves_no_process_and_a_readable_bag(tmp_path, sig, code):
    run = tmp_path / "run"
    log = tmp_path / "launch.log"
    proc = ddarm(["launch", str(scenario(tmp_path)), "--run-dir", str(run), "--domain-id", str(pick_domain_id())], log)
    try:
        wait_for(log, "[launch] simulated")  # the run is under way
        assert len(processes_with(str(run))) >= 5  # recorder, trajectory, feedforward, servos, plant
        os.kill(proc.pid, sig)
        assert proc.wait(timeout=60) == code, log.read_text()[-3000:]
        left = none_left(str(run))
        assert left == [], f"nodes outlived the launcher: {command_lines(left)}"
    finally:
        if proc.poll() is None:
            proc.kill()
        for pid in processes_with(str(run)):
            os.kill(pid, signal.SIGKILL)
    # closed by the recorder on its way out (SIGTERM from the launcher or from the kernel)
    assert (run / "bag" / "metadata.yaml").is_file()
    assert bagmod.info(run / "bag").topics["/joint_states"][1] > 100


@pytest.mark.parametrize(
    "sig",
    [signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGKILL],
    ids=["SIGINT", "SIGTERM", "SIGHUP", "SIGKILL"],
)
def test_record_stopped_by_a_signal_closes_its_bag_and_leaves_no_recorder(tmp_path, sig):
    bag = tmp_path / "bag"
    log = tmp_path / "record.log"
    env_domain = str(pick_domain_id())
    proc = subprocess.Popen(
        [sys.executable, "-m", "ddarm_sim.cli", "record", "-o", str(bag)],
        stdout=open(log, "wb"),
        stderr=subprocess.STDOUT,
        start_new_session=True,
        env={**os.environ, "ROS_DOMAIN_ID": env_domain},
    )
    try:
        wait_for(log, "recorder ready")
        os.kill(proc.pid, sig)
        assert proc.wait(timeout=30) == (-9 if sig == signal.SIGKILL else 0), log.read_text()
        assert none_left(f"output:={bag}") == []
    finally:
        if proc.poll() is None:
            proc.kill()
    text = log.read_text()
    assert "Traceback" not in text, text
    assert sig == signal.SIGKILL or "stopped by" in text, text
    assert (bag / "metadata.yaml").is_file()  # closed by the recorder, even after a SIGKILL of record


def test_a_bad_topic_spec_leaves_no_bag_behind(tmp_path):
    bag = tmp_path / "bag"
    r = subprocess.run(
        [sys.executable, "-m", "ddarm_sim.cli", "record", "-o", str(bag), "/x:no_such_pkg/msg/Nope"],
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, "ROS_DOMAIN_ID": str(pick_domain_id())},
    )
    assert r.returncode != 0 and "not a message type" in r.stdout + r.stderr
    assert not bag.exists()


def test_runs_go_to_the_current_directory(tmp_path, monkeypatch):
    from ddarm_sim.cli.arguments import runs_dir

    monkeypatch.chdir(tmp_path)
    assert runs_dir() == tmp_path / "runs"


def test_simulate_piped_prints_whole_lines(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "ddarm_sim.cli", "simulate", "step_joint_6", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0 and "\r" not in r.stdout and r.stdout.endswith("\n")
    assert all(line.startswith("[simulate]") for line in r.stdout.splitlines()), r.stdout


def test_a_failing_plant_step_ends_the_run_naming_the_plant(tmp_path):
    """A disturbance of 1e250 N m makes the state diverge: the plant's step raises; the
    plant reports it, exits 1, and the launcher stops the run (before: the barrier moved
    on and the run crept at u = 0, possibly for ever)."""
    path = scenario(tmp_path, duration_s=5.0, disturbance={"joint_torque_nm": [1.0e250, 0, 0, 0, 0, 0], "start_s": 0.2})
    run = tmp_path / "run"
    result = Launcher(path, run, quiet=True).run()
    assert result.exit_code == 1 and result.failed_node == "plant"
    assert result.cpu_s["plant"] > 0.1  # measured when reaped (rusage), dead or alive
    plant_log = (run / "logs" / "plant.log").read_text()
    assert "the plant failed at tick" in plant_log and "diverged" in plant_log
    assert none_left(str(run), timeout=5) == []


#: a console format without the message (rcutils): the nodes' log lines carry no words
NO_WORDS = "[{severity}] [{name}]"


def test_the_launcher_starts_and_follows_a_run_on_the_nodes_statuses_not_their_log_lines(tmp_path, monkeypatch):
    """Nodes whose log lines carry no words: the launcher still starts the graph once the
    recorder's latched status says it is ready and shows the plant's progress from its
    status (before: it read both from the lines; it waited a minute for the recorder and
    showed no progress)."""
    import io

    monkeypatch.setenv("RCUTILS_CONSOLE_OUTPUT_FORMAT", NO_WORDS)
    out = io.StringIO()
    run = tmp_path / "run"
    result = Launcher(
        scenario(tmp_path, duration_s=0.6), run, quiet=True, out=out, node_params={"plant": {"progress_period_s": 0.2}}
    ).run()
    text = out.getvalue()
    assert result.exit_code == 0, text
    assert "has not said it is ready" not in text
    assert [line.split()[2] for line in text.splitlines() if "simulated" in line] == ["0.200", "0.400", "0.600"], text
    assert "graph ready" not in (run / "logs" / "plant.log").read_text()  # no words in the logs


def test_a_run_whose_simulated_time_stops_is_stopped_by_the_launcher(tmp_path, monkeypatch):
    """A plant that stops advancing (SIGSTOP: it holds its tick, alive) is a run without
    progress: after stall_timeout_s the launcher says so, stops every node and exits 1. The
    nodes' log lines carry no words: the launcher follows the progress on the plant's status."""
    import io
    import threading

    monkeypatch.setenv("RCUTILS_CONSOLE_OUTPUT_FORMAT", NO_WORDS)
    run = tmp_path / "run"
    out = io.StringIO()
    # progress every 0.05 s simulated: the 3 s without progress the launcher waits for holds
    # down to 0.02x real time (at 1 s simulated, a machine below 0.33x would look stalled)
    launcher = Launcher(
        scenario(tmp_path),
        run,
        quiet=True,
        out=out,
        stall_timeout_s=3.0,
        node_params={"plant": {"progress_period_s": 0.05}},
    )
    stopped: list[int] = []

    def freeze_the_plant() -> None:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            plant = next((p for p in launcher.procs if p.name == "plant"), None)
            if plant is not None and "[launch] simulated" in out.getvalue():
                os.kill(plant.pid, signal.SIGSTOP)
                stopped.append(plant.pid)
                return
            time.sleep(0.05)

    threading.Thread(target=freeze_the_plant, daemon=True).start()
    t0 = time.monotonic()
    result = launcher.run()
    assert stopped, out.getvalue()
    assert result.exit_code == 1 and "no progress for 3 s" in out.getvalue(), out.getvalue()
    assert time.monotonic() - t0 < 100  # not the scenario's 600 s
    # where each process was: its threads' stacks in its log (the stopped plant's written
    # once it was continued), and the process went on to its clean stop
    for name in ("plant", "servos", "recorder"):
        log = (run / "logs" / f"{name}.log").read_text()
        assert re.search(r"(Current thread|Thread) 0x[0-9a-f]+ \(most recent call first\)", log), (name, log[-2000:])
    # the stopped plant was continued with its SIGINT (stop_all): it ended on it, not on SIGKILL
    plant = next(p for p in launcher.procs if p.name == "plant")
    assert plant.returncode != -signal.SIGKILL, plant.returncode
    assert none_left(str(run), timeout=30) == []


def test_a_run_directory_that_holds_a_bag_is_refused_before_any_process_starts(tmp_path):
    (tmp_path / "run" / "bag").mkdir(parents=True)
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "ddarm_sim.cli",
            "launch",
            "step_joint_6",
            "--run-dir",
            str(tmp_path / "run"),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2, out.stdout + out.stderr
    assert out.stderr.startswith("ddarm: error: ") and "exists" in out.stderr and "Traceback" not in out.stderr
    assert not (tmp_path / "run" / "logs").exists()  # nothing started
