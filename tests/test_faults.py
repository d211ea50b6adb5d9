"""Faults survived: a node killed mid-run, clean exits on SIGINT/SIGTERM, and two
graphs on different domains that do not see each other."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader

from ddarm_control.graph.announce import STACK_DUMP_SIGNAL
from ddarm_sim.recording.recover import recover
from ddarm_sim.testing import RosDomain, pick_domain_id, processes_with

pytestmark = pytest.mark.ros


def _launch_and_kill(
    tmp_path: Path,
    victim: str,
    extra: list[str],
    scenario: str = "default",
    env: dict[str, str] | None = None,
    stop_when: tuple[str, str] | None = None,
) -> tuple[int, str, Path]:
    """``ddarm launch`` with ``victim`` killed at 1 s simulated; the run goes to its end, or
    with ``stop_when`` (a node's log file of the run, a text) is stopped by a SIGINT to the
    launcher once that node has logged the text (an event, not a duration)."""
    run_dir = tmp_path / "killed-run"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "ddarm_sim.cli",
            "launch",
            scenario,
            "--run-dir",
            str(run_dir),
            "--quiet",
            "--domain-id",
            str(pick_domain_id()),
            *extra,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, **(env or {})},
    )
    log = ""
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        log += line
        if "simulated 1.000" in line or not line:
            break
    marker = str(run_dir / "params.yaml")
    pids = processes_with(marker, victim, exclude=("ddarm_sim.cli",))  # the node, not its launcher
    assert pids, f"no {victim} process found:\n{log}"
    for pid in pids:
        os.kill(pid, signal.SIGKILL)
    if stop_when is not None:
        node_log, text = run_dir / "logs" / stop_when[0], stop_when[1]
        deadline = time.monotonic() + 300
        while (
            proc.poll() is None
            and time.monotonic() < deadline
            and text not in (node_log.read_text(errors="replace") if node_log.exists() else "")
        ):
            time.sleep(0.2)
        time.sleep(1.0)  # its status goes out just after the log line
        proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=900)  # a guard against a hang: a 15 s run took 200 s at 0.07x
    assert not processes_with(marker, exclude=("ddarm_sim.cli",)), "processes left behind"
    return proc.returncode, log + out, run_dir / "bag"


def test_a_localhost_graph_shares_no_memory_with_other_processes(tmp_path):
    """No process of a launched localhost graph, the launcher's own (its node on the
    run's statuses) included, maps a Fast DDS shared-memory segment or port: a node that
    shares one with the plant and dies holding its port's lock (SIGKILL, a crash) blocks
    the plant's next write for ever (reproduced by tests/bench/shm_kill.py;
    ddarm_sim/config/fastdds_localhost.xml says why)."""
    domain = pick_domain_id()
    run_dir = tmp_path / "run"
    launch = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "ddarm_sim.cli",
            "launch",
            "hold",
            "--run-dir",
            str(run_dir),
            "--quiet",
            "--domain-id",
            str(domain),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    log = ""
    try:
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline and "simulated" not in log:
            line = launch.stdout.readline()
            log += line
            if not line:
                break
        pids = processes_with(str(run_dir))
        assert launch.pid in pids and len(pids) >= 7, log  # launcher, plant, servos, ff, trajectory, tf, recorder
        for pid in pids:
            shared = {
                line.split()[-1]
                for line in Path(f"/proc/{pid}/maps").read_text().splitlines()
                if "/dev/shm/fast" in line
            }
            assert not shared, (pid, Path(f"/proc/{pid}/cmdline").read_text(), shared)
    finally:
        launch.send_signal(signal.SIGINT)
        out, _ = launch.communicate(timeout=120)
    assert launch.returncode == 130, log + out


def test_servo_killed_mid_run_gets_the_safe_input_and_the_rest_goes_on(tmp_path):
    code, log, bag = _launch_and_kill(tmp_path, "__node:=servo_joint_4", ["--layout", "separate"])
    assert code == 1 and "node servo_joint_4 died" in log, log
    with AnyReader([bag]) as reader:  # the recorder kept recording and closed the bag
        drive, faults, cmds6 = [], [], set()
        for conn, _, raw in reader.messages():
            if conn.topic == "/ddarm/drive_state":
                drive.append(reader.deserialize(raw, conn.msgtype))
            elif conn.topic == "/ddarm/plant/status":
                faults += [s.message for s in reader.deserialize(raw, conn.msgtype).status]
            elif conn.topic == "/ddarm/joint_6/command":
                cmds6.add(reader.deserialize(raw, conn.msgtype).tick)
    faulted = [d for d in drive if d.faulted[3]]
    assert faulted and all(d.voltage[3] == 0.0 for d in faulted)  # u = 0 on joint 4
    assert not any(d.faulted[5] for d in drive)  # joint 6 kept its control
    assert any("joint_4" in m and "u = 0" in m for m in faults)
    assert max(cmds6) >= 1999  # to the end of the run


def test_plant_killed_stops_the_run_non_zero_without_hanging(tmp_path):
    code, log, _ = _launch_and_kill(tmp_path, "lib/ddarm_sim/plant", [])
    assert code == 1 and "node plant died" in log, log


def test_recorder_killed_the_graph_runs_on_and_the_bag_is_recoverable(tmp_path):
    code, log, bag = _launch_and_kill(tmp_path, "lib/ddarm_sim/recorder", [])
    assert code == 1 and "node recorder died" in log, log
    summary = recover(bag)
    with AnyReader([bag]) as reader:
        n = sum(1 for c, _, _ in reader.messages() if c.topic == "/joint_states")
    # the recovered bag holds what the recorder flushed before the kill (every 1 s of wall
    # time, flush_period_s): how many ticks that is depends on the machine's speed, so the
    # bound is only that some second's worth of ticks, at any speed above 0.2x, is there
    assert n == summary.topics["/joint_states"][1] and n > 200


@pytest.mark.parametrize(
    "package,name",
    [
        ("ddarm_sim", "plant"),
        ("ddarm_sim", "recorder"),
        ("ddarm_control", "servo"),
        ("ddarm_control", "servos"),
        ("ddarm_control", "feedforward"),
        ("ddarm_control", "trajectory"),
        ("ddarm_sim", "container"),
    ],
)
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_every_node_exits_cleanly_and_promptly(ros_domain, tmp_path, package, name, sig):
    params = {"output": str(tmp_path / "bag")} if name in ("recorder", "container") else None
    proc = ros_domain.start(package, name, params=params)
    ready = {"servos": "joint_6 ready", "container": "[container]: container:"}.get(name, "ready")
    assert proc.wait_for_output(ready, timeout=120), proc.log()
    # at once: the signal can land while the executor is still being set up (common.run_node
    # takes it in the main thread, so it ends the run there, never under a half-built executor)
    t0 = time.monotonic()
    proc.signal(sig)
    proc.proc.wait(timeout=30)
    # about a second here; 10 s holds on a loaded machine and still tells "ends on the
    # signal" from "hangs until the launcher's SIGKILL"
    assert time.monotonic() - t0 < 10.0
    assert proc.proc.returncode == 0, proc.log()
    if name in ("recorder", "container"):
        assert (tmp_path / "bag" / "metadata.yaml").is_file()


def test_two_graphs_on_different_domains_do_not_see_each_other(tmp_path):
    from sensor_msgs.msg import JointState

    from ddarm_control.graph.topics import tick_qos

    a, b = RosDomain(tmp_path / "a"), RosDomain(tmp_path / "b")  # two free domains, held
    assert a.domain_id != b.domain_id
    (tmp_path / "a").mkdir(), (tmp_path / "b").mkdir()
    try:
        a.start("ddarm_sim", "plant", params={"initial_position": [0.1] * 6})
        b.start("ddarm_sim", "plant", params={"initial_position": [-0.1] * 6})
        got_a = a.probe.subscribe(JointState, "/joint_states", tick_qos())
        got_b = b.probe.subscribe(JointState, "/joint_states", tick_qos())
        assert a.probe.spin_until(lambda: len(got_a) >= 3, 60)
        assert b.probe.spin_until(lambda: len(got_b) >= 3, 60)  # the second plant ran
        a.probe.spin_for(1.0)
        assert all(abs(m.position[0] - 0.1) < 1e-3 for m in got_a)  # only its own plant
        assert all(abs(m.position[0] + 0.1) < 1e-3 for m in got_b)
        assert len([n for n in a.probe.node.get_node_names() if n == "plant"]) == 1
    finally:
        a.close()
        b.close()


def short_lease_profile(directory: Path) -> Path:
    """The localhost graph's profile with a participant declared gone 5 s after its last
    announcement (Fast DDS's default: 20 s; the profile announces every 0.5 s), so that DDS
    notices a killed node within a short run (``ddarm launch`` takes it from
    $DDARM_LOCALHOST_PROFILE)."""
    from ddarm_sim.runs.processes import localhost_profile

    own = localhost_profile().read_text()
    lease = "<leaseDuration><sec>5</sec></leaseDuration>"
    assert own.count("<discovery_config>") == 1
    path = directory / "short_lease.xml"
    path.write_text(own.replace("<discovery_config>", "<discovery_config>" + lease))
    return path


def test_feedforward_killed_the_servos_go_on_and_report_it(tmp_path):
    """The servos keep the feedforward already received (its window's), go on
    commanding every tick, and report the node gone once DDS notices (its lease: 5 s
    here, short_lease_profile); the run is stopped once joint 4's servo has (each of the six
    notices on its own watchdog tick), so it is long enough whatever the machine's speed."""
    scenario = tmp_path / "long.yaml"
    scenario.write_text(
        "name: long\ndescription: ff killed\nduration_s: 300.0\n"
        "initial_position_deg: [0.0, 45.0, 0.0, -45.0, 0.0, 0.0]\n"
        "reference:\n  - {type: sinusoid, joint: joint_4, amplitude_deg: 10.0, frequency_hz: 0.5}\n"
        "feedforward: {components: full}\n"
    )
    code, log, bag = _launch_and_kill(
        tmp_path,
        "lib/ddarm_control/feedforward",
        [],
        scenario=str(scenario),
        env={"DDARM_LOCALHOST_PROFILE": str(short_lease_profile(tmp_path))},
        stop_when=("servos.log", "[servo_joint_4]: feedforward node gone"),
    )
    assert code == 128 + signal.SIGINT and "node feedforward died" in log, log
    with AnyReader([bag]) as reader:
        gone_at, plant, ticks4 = None, [], {}
        for conn, log_ns, raw in reader.messages():
            if conn.topic == "/ddarm/servo_joint_4/status":
                if any("feedforward node gone" in s.message for s in reader.deserialize(raw, conn.msgtype).status):
                    gone_at = log_ns if gone_at is None else gone_at
            elif conn.topic == "/ddarm/plant/status":
                plant += [s.message for s in reader.deserialize(raw, conn.msgtype).status]
            elif conn.topic == "/ddarm/joint_4/command":
                ticks4[reader.deserialize(raw, conn.msgtype).tick] = log_ns
    assert gone_at is not None, "no report of the feedforward node gone"
    assert not any("no command" in m for m in plant), plant  # no joint was faulted
    last = max(ticks4)
    assert last > 1000 and set(ticks4) == set(range(last + 1))  # every tick answered, past the kill
    assert ticks4[last] > gone_at  # and on after the report


def test_plant_gone_the_servo_reports_it_and_stops_commanding(ros_domain):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState

    from ddarm_control.graph.topics import event_qos, tick_qos
    from ddarm_msgs.msg import JointCommand

    servo = ros_domain.start(
        "ddarm_control",
        "servo",
        node_name="servo_joint_4",
        params={"joint": "joint_4", "require_feedforward": False, "state_timeout_s": 0.5},
        args=["--ros-args", "-r", "__node:=servo_joint_4"],
        name="servo",
    )
    traj = ros_domain.start("ddarm_control", "trajectory")  # a hold reference to answer
    assert servo.wait_for_output("ready", timeout=120), servo.log()
    assert traj.wait_for_output("trajectory ready", timeout=120), traj.log()
    probe = ros_domain.probe
    status = probe.subscribe(DiagnosticArray, "/ddarm/servo_joint_4/status", event_qos())
    commands = probe.subscribe(JointCommand, "/ddarm/joint_4/command", tick_qos())
    pub = probe.node.create_publisher(JointState, "/joint_states", tick_qos())
    assert probe.wait_for_subscribers(pub, 1, timeout=30)
    k, seen, waited = 0, False, None

    def missing():
        return any("no state from the plant" in s.message for a in status for s in a.status)

    for _ in range(3):  # a report sent before our reader matched is lost: the plant "returns", dies again
        answered = len(commands)
        while len(commands) == answered and k < 900:  # a plant that sends states until answered, then dies
            msg = JointState(name=[f"joint_{i}" for i in range(1, 7)], position=[0.0] * 6, velocity=[0.0] * 6)
            msg.header.stamp.nanosec = k * 1_000_000
            pub.publish(msg)
            probe.spin_for(0.01)
            k += 1
        assert len(commands) > answered, "the servo never answered a state"
        t_gone = time.monotonic()  # the last state went out before this
        seen = probe.spin_until(missing, 10.0)
        waited = time.monotonic() - t_gone
        if seen:
            break
    assert seen, [s.message for a in status for s in a.status]
    # never before its state_timeout_s (0.5 s) since the last state: a bound that lateness
    # under load cannot break (the 10 s of the wait above tells a watchdog from none)
    assert waited > 0.5 - 0.1, waited
    n = len(commands)
    probe.spin_for(1.0)
    assert len(commands) == n and servo.alive()  # it stopped commanding and keeps running


def test_an_exception_in_a_callback_is_logged_and_the_node_keeps_running(ros_domain, tmp_path):
    """run_node (every DDArm executable's loop): a callback that raises is logged with its
    traceback, the node's other callbacks go on, and the process ends normally; in the
    container's intra-process delivery too (its loop logs and goes on)."""
    script = tmp_path / "raising.py"
    script.write_text("""
import sys
from ddarm_control.graph.run import run_node
from ddarm_control.graph.intra_process import GraphNode, IntraProcess, install
from std_msgs.msg import String

bus = IntraProcess() if sys.argv[1] == "container" else None

def factory():
    install(bus)
    node = GraphNode("raising")
    install(None)
    node.ticks, node.stop_requested = 0, False
    def tick():
        node.ticks += 1
        if node.ticks == 3:
            raise RuntimeError("deliberate failure in a timer")
        if node.ticks == 10:
            print("ten ticks", flush=True)
            node.stop_requested = True
    node.create_timer(0.01, tick)
    if bus is not None:
        pub = node.create_publisher(String, "/x", 10)
        def on_x(msg):
            raise ValueError("deliberate failure in a delivery")
        node.create_subscription(String, "/x", on_x, 10)
        bus.connect()
        pub.publish(String(data="boom"))
    return node

sys.exit(run_node(factory, between=(lambda ending: bus.drain(0.01, poll=ending)) if bus else None))
""")
    for mode in ("plain", "container"):
        proc = ros_domain.start_argv([sys.executable, str(script), mode], f"raising-{mode}")
        assert proc.proc.wait(timeout=60) == 0, proc.log()
        log = proc.log()
        assert "callback failed, node keeps running" in log and "deliberate failure in a timer" in log, log
        assert "ten ticks" in log, log  # it went on after the failure
        if mode == "container":
            assert "callback on /x failed, node keeps running" in log, log


#: (package, executable, arguments) of the nodes the start-up signal test starts in turn
STARTED = [
    ("ddarm_control", "feedforward", []),
    ("ddarm_control", "trajectory", []),
    ("ddarm_control", "servos", []),
    ("ddarm_sim", "plant", ["--ros-args", "-p", "startup_timeout_s:=600.0"]),
    ("ddarm_sim", "state_publisher", []),
    ("ddarm_sim", "recorder", ["--ros-args", "-p", "output:={dir}/bag_{i}"]),
]
#: a start ends cleanly (0) or, signalled during its imports, by the signal's default
#: action (-2, -15: nodes/entry.py): never a traceback (1) or an abort (-6)
CLEAN_ENDS = (0, -signal.SIGINT, -signal.SIGTERM)
#: a SIGINT while the interpreter itself starts (its standard streams, its site module:
#: before any code of the program runs) ends it so, with exit status 1: Python's own
INTERPRETER_START = "Fatal Python error: init_"


def test_a_node_whose_teardown_hangs_in_native_code_ends_itself(ros_domain, tmp_path):
    """A node process whose teardown never returns, blocked in native code that holds the
    GIL (as Fast DDS 2.14's participant destruction once deadlocked), runs no Python signal
    handler, so neither a second SIGTERM nor its launcher's death ends it: run_node's
    watchdog does, TEARDOWN_TIMEOUT_S later, with exit status 1 and its stacks on stderr."""
    from ddarm_control.graph.run import TEARDOWN_TIMEOUT_S

    script = tmp_path / "stuck.py"
    script.write_text("""
import ctypes, sys
from ddarm_control.graph.run import run_node
from ddarm_control.graph.intra_process import GraphNode

class Stuck(GraphNode):
    def __init__(self):
        super().__init__("stuck")
        print("ready", flush=True)

    def destroy_node(self):  # C calls that keep the GIL (PyDLL): a lock taken twice, never given
        libc, mutex = ctypes.PyDLL(None), ctypes.create_string_buffer(64)  # (zeros: a default mutex)
        libc.pthread_mutex_lock(mutex)
        libc.pthread_mutex_lock(mutex)  # a signal does not end this wait (as it ends a sleep)

sys.exit(run_node(Stuck))
""")
    proc = ros_domain.start_argv([sys.executable, str(script)], "stuck")
    assert proc.wait_for_output("ready", 60), proc.log()
    proc.signal(signal.SIGTERM)
    time.sleep(1.0)
    proc.signal(signal.SIGTERM)  # not heard: the GIL is held
    assert proc.proc.wait(timeout=TEARDOWN_TIMEOUT_S + 50) == 1, proc.log()
    log = proc.log()
    assert "Timeout" in log and "in destroy_node" in log, log


def ended_cleanly(returncode: int, output: str) -> bool:
    python_start = output.startswith(INTERPRETER_START) and "KeyboardInterrupt" in output
    return returncode in CLEAN_ENDS or (returncode == 1 and python_start)


def _started(argv: list[str], env: dict[str, str]):
    """The process and an event set once it has said it is ready (its set-up done); its
    output is collected meanwhile."""
    import threading

    proc = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    ready, lines = threading.Event(), []

    def read() -> None:
        for line in iter(proc.stdout.readline, b""):
            lines.append(line)
            if b" ready" in line:
                ready.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    return proc, ready, lines, reader


def test_a_sigint_the_interpreter_reported_as_it_started_still_ends_the_node():
    """CPython 3.11 reports a KeyboardInterrupt raised while it looks at sys.path[0]
    ("Failed checking if argv[0] is an import path entry") and runs the program: the node
    ends by that SIGINT before its start-up (a CI rehearsal's feedforward ran on instead,
    "did not end within 20 s"). The interpreter's state is made as it leaves it."""
    from ddarm_sim.runs.processes import graph_env

    code = "import sys; sys.last_value = KeyboardInterrupt(); from ddarm_control.nodes.entry import feedforward; feedforward()"
    out = subprocess.run([sys.executable, "-c", code], env=graph_env(pick_domain_id()), capture_output=True, timeout=30)
    assert out.returncode == -signal.SIGINT and b"feedforward ready" not in out.stderr, out.stderr[-2000:]


@pytest.mark.slow
def test_a_node_signalled_at_a_random_moment_of_its_start_up_ends_cleanly_200_times(tmp_path):
    """SIGINT or SIGTERM, 200 starts over six executables (two at a time) with fixed
    seeds: half the starts at a random moment of its first 1.5 s (the interpreter's start, the imports),
    the others within 0.3 s of the node's "ready" line (the end of its set-up, its first
    spins: whatever the machine's load, which moves the imports' end); each must end
    cleanly within 20 s, one signalled after its "ready" with exit status 0. (The EventsExecutor's destructor once aborted a node signalled
    during its set-up; a signal during the imports gave a KeyboardInterrupt traceback.)"""
    import random
    from concurrent.futures import ThreadPoolExecutor

    from ddarm_sim.runs.processes import executable_path, graph_env

    ends: dict[str, int] = {}
    bad: list[tuple] = []

    def start(i: int, env: dict[str, str]) -> None:
        rng = random.Random(200 + i)  # each start's moment and signal, whichever lane runs it
        package, name, args = STARTED[i % len(STARTED)]
        argv = [str(executable_path(package, name)), *(a.format(dir=tmp_path, i=i) for a in args)]
        proc, ready, lines, reader = _started(argv, env)
        after_ready = (i // 2) % 2 == 1
        if after_ready and not ready.wait(120):
            bad.append((name, "never said it was ready", b"".join(lines).decode(errors="replace")[-600:]))
        time.sleep(rng.uniform(0.0, 0.3) if after_ready else rng.uniform(0.0, 1.5))
        proc.send_signal(rng.choice([signal.SIGINT, signal.SIGTERM]))
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:  # where it hangs: its threads' stacks (faulthandler), then kill
            proc.send_signal(STACK_DUMP_SIGNAL)
            time.sleep(2.0)
            proc.kill()
            proc.wait()
            reader.join(10)
            bad.append((name, "did not end within 20 s", b"".join(lines).decode(errors="replace")[-6000:]))
            return
        reader.join(10)
        out = b"".join(lines).decode(errors="replace")
        key = f"{proc.returncode}{' after ready' if after_ready else ''}"
        ends[key] = ends.get(key, 0) + 1
        if not ended_cleanly(proc.returncode, out) or (after_ready and proc.returncode != 0):
            bad.append((name, proc.returncode, out[-600:]))

    envs = [graph_env(pick_domain_id()) for _ in range(2)]

    def lane(k: int) -> None:  # two starts at a time, each lane on a domain of its own
        for i in range(k, 200, 2):
            start(i, envs[k])

    # the nodes start as from a terminal, SIGINT at its default action: a test run in the
    # background of a non-interactive shell (a CI job) has SIGINT ignored, which its
    # children inherit, and a SIGINT before DDArm's guard exists (the interpreter's start,
    # the first imports) is then lost: the node runs on, and "did not end within 20 s".
    # A Python handler here makes an exec'd child's SIGINT default.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with ThreadPoolExecutor(2) as pool:
            list(pool.map(lane, (0, 1)))
    finally:
        signal.signal(signal.SIGINT, previous)
    if bad:  # in full: where a hung node was is at the end of its output
        pytest.fail(f"{ends}\n" + "\n\n".join(f"{n}: {why}\n{out}" for n, why, out in bad[:3]), pytrace=False)


def test_a_recorder_signalled_as_it_says_ready_leaves_a_closed_bag(tmp_path):
    """SIGTERM or SIGINT the moment the recorder's "recorder ready" line is read (its
    constructor still running: it said so before its last statuses): the bag is closed
    (metadata.yaml, readable), never left open. Before, the signal raised inside the
    constructor and the bag stayed unclosed, every time."""
    from ddarm_sim.recording.bag import info
    from ddarm_sim.runs.processes import executable_path, graph_env

    env = graph_env(pick_domain_id())
    for k, sig in enumerate((signal.SIGTERM, signal.SIGINT, signal.SIGTERM)):
        bag = tmp_path / f"bag_{k}"
        argv = [str(executable_path("ddarm_sim", "recorder")), "--ros-args", "-p", f"output:={bag}"]
        proc, ready, lines, reader = _started(argv, env)
        assert ready.wait(120), b"".join(lines).decode(errors="replace")
        proc.send_signal(sig)
        assert proc.wait(timeout=30) == 0, b"".join(lines).decode(errors="replace")
        reader.join(10)
        assert (bag / "metadata.yaml").is_file(), b"".join(lines).decode(errors="replace")[-2000:]
        info(bag)  # it reads
