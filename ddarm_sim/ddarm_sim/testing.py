"""Topic-level testing of a DDArm graph: processes on a private domain, a probe node.

Use from pytest (``pytest_plugins = ["ddarm_sim.testing"]`` in a conftest.py):

    def test_plant_publishes(ros_domain):
        plant = ros_domain.start("ddarm_sim", "plant", params={"duration_s": 0.01})
        msgs = ros_domain.probe.collect(JointState, "/joint_states", count=1, timeout=30)

Every process gets the test's own ROS_DOMAIN_ID and localhost-only discovery; the
fixture stops every process it started (SIGINT, then SIGKILL) even when a test fails.
Executables are found the way ``ros2 run`` finds them: the package prefix from the
ament index, then ``lib/<package>/<executable>``.
"""

from __future__ import annotations

import os
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from ddarm_sim.runs.node_params import Layout
from ddarm_sim.runs.processes import (  # noqa: F401 (re-exported)
    GraphProcess,
    claim_domain,
    domain_for,
    executable_path,
    graph_env,
    params_file,
    pick_domain_id,
)

#: what a launched run and ``ddarm simulate`` of the same scenario share bit for bit
TAPE_FIELDS = ("position", "velocity", "true_position", "true_velocity", "voltage", "torque")

#: node parameters for a launched run that must equal ``ddarm simulate``: a fault timeout
#: no healthy run reaches, so that a servo descheduled for a second on a loaded machine
#: delays the run instead of faulting its joint (``Launcher(..., node_params=SAME_BITS)``)
SAME_BITS = {"plant": {"fault_timeout_s": 60.0}}


def free_port() -> int:
    """A TCP port on 127.0.0.1 free now (for a server a test starts: a live view, a Dask
    scheduler)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def scenario_variant(directory: Path, base: str | Path, stem: str = "variant", **changes: Any) -> Path:
    """A shipped scenario (or scenario file) with top-level keys changed, written to
    ``directory/<stem>.yaml``: a dict value is merged into that key's dict (``plant={"seed":
    7}`` keeps the other plant keys), any other value replaces the key's."""
    import yaml

    from ddarm_sim.runs.scenario import find_scenario

    data = yaml.safe_load(find_scenario(str(base)).read_text())
    for key, value in changes.items():
        data[key] = {**(data.get(key) or {}), **value} if isinstance(value, dict) else value
    path = Path(directory) / f"{stem}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def assert_same_bits(bag: Path, scenario: str | Path, fields: tuple[str, ...] = TAPE_FIELDS) -> None:
    """The run recorded in ``bag`` equals ``ddarm simulate`` of ``scenario``, field by field
    (np.array_equal; the tape's NaN rows at the same places)."""
    import numpy as np

    from ddarm_sim.analysis.bag_tape import bag_to_tape
    from ddarm_sim.runs.scenario import find_scenario, load_scenario
    from ddarm_sim.runs.simulate import simulate

    recorded, expected = bag_to_tape(bag), simulate(load_scenario(find_scenario(str(scenario))))
    for name in fields:
        np.testing.assert_array_equal(getattr(recorded, name), getattr(expected, name), err_msg=name)


def as_killed(bag) -> None:
    """Leave a ``BagWriter``'s bag as a SIGKILL would now: its files as they are on disk
    (up to its last ``flush``), without their summaries or the bag's metadata.yaml."""
    on_disk = {f.name: (bag.path / f.name).read_bytes() for f in bag.files}
    bag.close()
    for name, data in on_disk.items():
        (bag.path / name).write_bytes(data)
    (bag.path / "metadata.yaml").unlink()


def run_cli(
    *args: str, cwd: Path | None = None, env: dict[str, str] | None = None, timeout: float = 600.0
) -> subprocess.CompletedProcess[str]:
    """``ddarm ARGS...`` as a user runs it (this Python, ``python -m ddarm_sim.cli``),
    its output captured as text."""
    import sys

    return subprocess.run(
        [sys.executable, "-m", "ddarm_sim.cli", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def processes_with(*texts: str, exclude: tuple[str, ...] = ()) -> list[int]:
    """PIDs of the running processes whose command line contains every one of ``texts``
    and none of ``exclude`` (Linux /proc), e.g. a run directory: every node of a launched
    run names its params file there."""
    found = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit() or int(d.name) == os.getpid():
            continue
        try:
            cmdline = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            state = (d / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if (
            all(t in cmdline for t in texts) and not any(x in cmdline for x in exclude) and state != "Z"
        ):  # a zombie has ended (its parent will reap it)
            found.append(int(d.name))
    return found


class Probe:
    """An in-test rclpy node on the graph's domain, with waiting helpers."""

    def __init__(self, domain_id: int) -> None:
        from rclpy.executors import SingleThreadedExecutor

        from ddarm_sim.runs.status_watch import graph_node

        self.node = graph_node("ddarm_test_probe", domain_id, graph_env(domain_id))  # as the graph talks
        self.context = self.node.context
        self.executor = SingleThreadedExecutor(context=self.context)
        self.subscriptions: dict[str, Any] = {}  # subscribe's, by topic (rclpy Subscriptions)
        self.executor.add_node(self.node)

    def spin_until(self, condition: Callable[[], bool], timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if condition():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return condition()

    def spin_for(self, seconds: float) -> None:
        self.spin_until(lambda: False, seconds)

    def subscribe(self, msg_type, topic: str, qos=None) -> list:
        """Messages of ``topic`` as they arrive. ``qos``: default, one that matches the
        graph's publisher of that topic (ddarm_control.graph.topics.subscriber_qos)."""
        from ddarm_control.graph.topics import subscriber_qos

        received: list = []
        self.subscriptions[topic] = self.node.create_subscription(
            msg_type, topic, received.append, qos or subscriber_qos(topic)
        )
        return received

    def wait_for_publishers(self, topic: str, count: int = 1, timeout: float = 30.0) -> bool:
        """Until ``subscribe``'s subscription of ``topic`` is matched with ``count``
        publishers: what they publish from then on reaches it (a volatile topic's earlier
        messages never do)."""
        return self.spin_until(lambda: self.subscriptions[topic].get_publisher_count() >= count, timeout)

    def collect(self, msg_type, topic: str, count: int, timeout: float, qos=None) -> list:
        """``count`` messages of ``topic``; raises TimeoutError saying what is missing
        (no publisher, or publishers whose QoS does not match) when they do not come."""
        received = self.subscribe(msg_type, topic, qos)
        if not self.spin_until(lambda: len(received) >= count, timeout):
            raise TimeoutError(self._why_not(topic, count, len(received), timeout))
        return received

    def _why_not(self, topic: str, count: int, got: int, timeout: float) -> str:
        pubs = self.node.get_publishers_info_by_topic(topic)
        text = f"{got} of {count} messages on {topic} within {timeout:g} s; "
        if not pubs:
            return text + "no publisher of that topic on this domain (is the node running, on this ROS_DOMAIN_ID?)"
        qos = ", ".join(
            f"{p.node_name}: {p.qos_profile.reliability.name.lower()}/{p.qos_profile.durability.name.lower()}"
            for p in pubs
        )
        subs = [s for s in self.node.get_subscriptions_info_by_topic(topic) if s.node_name == self.node.get_name()]
        mine = (
            f"{subs[-1].qos_profile.reliability.name.lower()}/{subs[-1].qos_profile.durability.name.lower()}"
            if subs
            else "?"
        )
        return text + (
            f"publishers ({qos}) and this subscription ({mine}): a reliable or transient-local "
            f"subscription gets nothing from a best-effort or volatile publisher; or the "
            f"publisher sent nothing in that time"
        )

    def wait_for_subscribers(self, publisher, count: int = 1, timeout: float = 30.0) -> bool:
        return self.spin_until(lambda: publisher.get_subscription_count() >= count, timeout)

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


class RosDomain:
    """A private ROS domain for one test: start processes, probe topics, clean up."""

    def __init__(self, workdir: Path, domain_id: int | None = None) -> None:
        self.domain_id, self.lease = domain_for(domain_id)
        self.workdir = workdir
        self.env = graph_env(self.domain_id)
        self.processes: list[GraphProcess] = []
        self._probe: Probe | None = None

    @property
    def probe(self) -> Probe:
        if self._probe is None:
            self._probe = Probe(self.domain_id)
        return self._probe

    def start(
        self,
        package: str,
        executable: str,
        *,
        params: dict[str, Any] | None = None,
        node_name: str | None = None,
        args: list[str] | None = None,
        name: str | None = None,
    ) -> GraphProcess:
        argv = [str(executable_path(package, executable)), *(args or [])]
        if params:
            argv += ["--ros-args", "--params-file", str(params_file({node_name or "/**": params}, self.workdir))]
        label = name or executable
        proc = GraphProcess(argv, self.env, self.workdir / f"{label}-{len(self.processes)}.log", label)
        self.processes.append(proc)
        return proc

    def start_argv(self, argv: list[str], name: str) -> GraphProcess:
        proc = GraphProcess(argv, self.env, self.workdir / f"{name}-{len(self.processes)}.log", name)
        self.processes.append(proc)
        return proc

    def close(self) -> None:
        for proc in self.processes:
            proc.stop()
        if self._probe is not None:
            self._probe.close()
        if self.lease is not None:
            self.lease.release()


try:
    import pytest

    @pytest.fixture
    def ros_domain(tmp_path) -> Iterator[RosDomain]:
        """A private domain; every process started through it is stopped afterwards."""
        domain = RosDomain(tmp_path)
        try:
            yield domain
        finally:
            domain.close()
            for proc in domain.processes:
                if proc.proc.returncode not in (0, None, -2, -15):
                    print(f"--- {proc.name} exited {proc.proc.returncode}; log:\n{proc.log()[-3000:]}")
except ImportError:  # pytest is only needed for the fixture
    pass


#: where ``launch_hold`` holds the arm: the shoulder at 45 deg, loaded by gravity
HOLD_Q0_DEG = (0.0, 45.0, 0.0, 0.0, 0.0, 0.0)


def launch_hold(ros_domain, tmp_path, duration_s: float, *options: str, q0_deg=HOLD_Q0_DEG):
    """``ddarm launch`` of the arm held at ``q0_deg`` for ``duration_s`` (full feedforward),
    to send trajectories to: (the launch, its run directory, the /clock, the trajectory
    node's statuses, a publisher of /ddarm/joint_trajectory)."""
    import sys

    import yaml
    from diagnostic_msgs.msg import DiagnosticArray
    from rosgraph_msgs.msg import Clock
    from trajectory_msgs.msg import JointTrajectory

    scenario = tmp_path / "hold.yaml"
    scenario.write_text(
        yaml.safe_dump(
            {
                "name": "hold",
                "description": "hold, for user trajectories",
                "duration_s": duration_s,
                "initial_position_deg": list(q0_deg),
                "feedforward": {"components": "full"},
            }
        )
    )
    run = tmp_path / "run"
    argv = [
        sys.executable,
        "-m",
        "ddarm_sim.cli",
        "launch",
        str(scenario),
        "--run-dir",
        str(run),
        *options,
        "--domain-id",
        str(ros_domain.domain_id),
        "--quiet",
    ]
    launch = ros_domain.start_argv(argv, "launch")
    probe = ros_domain.probe
    clock = probe.subscribe(Clock, "/clock")
    status = probe.subscribe(DiagnosticArray, "/ddarm/trajectory/status")
    pub = probe.node.create_publisher(JointTrajectory, "/ddarm/joint_trajectory", 10)
    return launch, run, clock, status, pub


def launch_beside(tmp_path: Path, scenario: Path, layout: Layout, argv: list[str], ready: str, name: str):
    """A lockstep launch of ``scenario`` (SAME_BITS' parameters, in ``tmp_path / "run"``)
    on the domain of a process of the test's (``argv``, started first and waited for
    until its log says ``ready``), which must live through the whole run: (the launch's
    result, the process's log, every log of the run, joined)."""
    from ddarm_sim.runs.launch import Launcher
    from ddarm_sim.runs.processes import GraphProcess, graph_env

    lease = claim_domain()
    helper = GraphProcess(argv, graph_env(lease.id), tmp_path / f"{name}.log", name)
    try:
        assert helper.wait_for_output(ready, timeout=60), helper.log()
        result = Launcher(
            scenario, tmp_path / "run", layout=layout, quiet=True, domain_id=lease.id, node_params=SAME_BITS
        ).run()
        assert helper.alive(), helper.log()[-3000:]  # it ran for the whole run
    finally:
        helper.stop()
        lease.release()
    logs = "".join(p.read_text() for p in (tmp_path / "run" / "logs").glob("*.log"))
    assert result.exit_code == 0, logs[-5000:]
    return result, helper.log(), logs
