"""The graph distributed for real: the plant side and the servos in two network
namespaces joined by a veth pair, discovery and data over that link only (UDP; no
shared memory), and the same bits as the single-host run (issue 7, "Across hosts").

Needs root for ``ip netns`` (CI on this machine kind runs as root); skipped otherwise,
with the reason. How to run the graph on two real machines: ddarm_sim/ddarm_sim/runs/README.md, "Two machines".
"""

from __future__ import annotations

import io
import os
import shutil
import subprocess

import numpy as np
import pytest

from ddarm_sim.analysis.bag_tape import bag_to_tape
from ddarm_sim.runs.launch import Launcher
from ddarm_sim.runs.scenario import find_scenario, load_scenario
from ddarm_sim.runs.simulate import simulate

pytestmark = [pytest.mark.ros, pytest.mark.slow]
SCENARIO = "step_joint_6"


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=10)


def _netns_available() -> str:
    """'' when network namespaces can be made here, else why not."""
    if shutil.which("ip") is None:
        return "iproute2 (ip) is not installed"
    if os.geteuid() != 0:
        return "ip netns needs root"
    probe = f"ddarm-probe-{os.getpid()}"
    made = _ip("netns", "add", probe)
    _ip("netns", "del", probe)
    return "" if made.returncode == 0 else f"ip netns add failed: {made.stderr.strip()}"


@pytest.fixture
def two_hosts():
    """Namespaces host_a (10.x.y.1) and host_b (10.x.y.2) on one veth link; removed after."""
    why = _netns_available()
    if why:
        pytest.skip(why)
    pid = os.getpid()
    a, b = f"ddarm-a-{pid}", f"ddarm-b-{pid}"
    net = f"10.{200 + pid % 50}.{pid % 250}"
    va, vb = f"dda{pid % 100000}", f"ddb{pid % 100000}"
    try:
        for cmd in (
            ["netns", "add", a],
            ["netns", "add", b],
            ["link", "add", va, "type", "veth", "peer", "name", vb],
            ["link", "set", va, "netns", a],
            ["link", "set", vb, "netns", b],
            ["-n", a, "addr", "add", f"{net}.1/24", "dev", va],
            ["-n", b, "addr", "add", f"{net}.2/24", "dev", vb],
            ["-n", a, "link", "set", va, "up"],
            ["-n", b, "link", "set", vb, "up"],
            ["-n", a, "link", "set", "lo", "up"],
            ["-n", b, "link", "set", "lo", "up"],
            # DDS discovery is multicast: route it over the link
            ["-n", a, "route", "add", "224.0.0.0/4", "dev", va],
            ["-n", b, "route", "add", "224.0.0.0/4", "dev", vb],
        ):
            done = _ip(*cmd)
            assert done.returncode == 0, f"ip {' '.join(cmd)}: {done.stderr}"
        yield a, b, vb
    finally:
        _ip("netns", "del", a)  # deleting a namespace deletes its end of the veth
        _ip("netns", "del", b)


def _rx_bytes(ns: str, dev: str) -> int:
    out = _ip("-n", ns, "-s", "-j", "link", "show", dev)
    import json

    return int(json.loads(out.stdout)[0]["stats64"]["rx"]["bytes"])


def test_plant_and_servos_on_two_hosts_give_the_same_bits(two_hosts, tmp_path, monkeypatch):
    host_a, host_b, link_b = two_hosts
    monkeypatch.setenv("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")  # no shared memory across "hosts"
    on_a = ["ip", "netns", "exec", host_a]
    prefix = {name: on_a for name in ("recorder", "trajectory", "feedforward", "state_publisher", "plant")}
    prefix["servos"] = ["ip", "netns", "exec", host_b]
    before = _rx_bytes(host_b, link_b)
    # UDP only, the recorder too: the kernel charges each small datagram ~1 kB of the
    # socket's receive buffer (212 kB by default), so the launcher's window of 25 ticks
    # (10 datagrams a tick) can overflow it while the low-priority recorder waits for a core
    # (seen: 3-4 ticks lost on every topic); 5 ticks stays well inside it. Shared memory
    # (every other run, and a recorder beside its plant on a real host) has no such limit.
    out = io.StringIO()
    result = Launcher(
        find_scenario(SCENARIO),
        tmp_path / "run",
        localhost_only=False,
        quiet=True,
        out=out,
        command_prefix=prefix,
        node_params={"plant": {"recorder_window_ticks": 5, "progress_period_s": 0.2}},
    ).run()
    logs = {p.name: p.read_text()[-2000:] for p in (tmp_path / "run" / "logs").glob("*.log")}
    assert result.exit_code == 0, logs
    # the launcher has no view of the namespaces' DDS: it followed the run on the nodes' lines
    text = out.getvalue()
    assert "has not said it is ready" not in text, text
    assert [line.split()[2] for line in text.splitlines() if "simulated" in line] == ["0.200", "0.400", "0.600"], text
    crossed = _rx_bytes(host_b, link_b) - before
    ticks = load_scenario(find_scenario(SCENARIO)).num_ticks
    # and read the run's summary and the bag's coverage from their closing lines
    assert result.summary is not None and result.summary.tick == ticks, result.summary
    assert result.coverage is not None and result.coverage.complete, result.coverage
    assert crossed > ticks * 100, f"only {crossed} bytes reached host_b: the state did not cross the link"
    from ddarm_sim.recording.bag import info

    counts = {name: c for name, (_, c) in info(result.bag).topics.items()}
    short = {
        n: counts.get(n, 0)
        for n in ("/joint_states", "/ddarm/ground_truth", "/ddarm/joint_6/command")
        if counts.get(n, 0) < ticks + 1
    }
    assert not short, f"the bag misses ticks ({ticks + 1} expected): {short}"
    recorded = bag_to_tape(result.bag)
    expected = simulate(load_scenario(find_scenario(SCENARIO)))
    plant_log = [line for line in logs.get("plant.log", "").splitlines() if "no command" in line or "finished" in line]
    for name in ("true_position", "true_velocity", "position", "velocity"):
        np.testing.assert_array_equal(
            getattr(recorded, name), getattr(expected, name), err_msg=f"{name}; plant: {plant_log}"
        )
