"""``ddarm launch``: the node graph of a scenario as OS processes.

Processes (``layout``): recorder (first, so nothing is missed), trajectory,
state_publisher, feedforward, the six servo nodes (one process, "composed", the
default; or one each, "separate"), and the plant (last; it holds tick 0 until every
servo and the recorder are subscribed); or all of these nodes in one process
("container"), which hands messages between them without DDS. All get the run's own
ROS_DOMAIN_ID and localhost-only discovery unless ``localhost_only=False``. Each
node's output is prefixed with its name; progress is shown in simulated seconds. The
launcher follows the run on the recorder's and the plant's latched statuses (its own node,
runs/status_watch.py), or on their log lines where a command prefix runs them elsewhere.
The run ends when the plant finishes the scenario (or on Ctrl-C / SIGTERM): the
other nodes are stopped, the recorder last so it closes the bag. If a node other
than the plant dies, the launcher names it at once and the run goes on (the plant
applies the safe input to joints without commands; a dead recorder leaves a bag that
``ddarm bag recover`` repairs); the exit status is then 1. If the plant dies, every
node is stopped and the exit status is 1. It never leaves processes behind: SIGINT,
SIGTERM and SIGHUP stop every node (SIGINT, then SIGTERM, then SIGKILL, on one deadline)
and the launcher exits 128 + the signal's number; if the launcher itself is killed, each
node gets SIGTERM from the kernel (a parent-death signal) and the recorder closes its bag.
"""

from __future__ import annotations

import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import yaml

from ddarm_control.graph import announce
from ddarm_description.errors import DDArmError
from ddarm_sim.analysis.run_header import RunFacts
from ddarm_sim.graph.view import view_arguments, where
from ddarm_sim.runs.node_params import (
    LAYOUT_WORDS,
    LAYOUTS,
    Layout,
    check_against_declarations,
    controller_nodes,
    default_layout,
    node_parameters,
    own_servo_joints,
    record_servo_states,
)
from ddarm_sim.runs.processes import GraphProcess, domain_for, dump_stacks, executable_path, graph_env, stop_all
from ddarm_sim.runs.scenario import Scenario, check_room, free_disk_bytes, load_scenario

#: a run whose plant reports no progress (a simulated second; the plant logs every
#: ``progress_period_s``) for this long is stopped: at u = 0 after every fault timeout a
#: zombie run would otherwise creep on for ever
STALL_TIMEOUT_S = 120.0


#: how long the launcher waits for the recorder's "recorder ready" before it starts the
#: other nodes: its subscriptions take a few seconds on a loaded machine; a minute is a
#: recorder that will not come (its log says why)
RECORDER_READY_TIMEOUT_S = 60.0

#: at a run's end, how long the launcher waits for the plant's and the recorder's closing
#: statuses it has not yet heard (the plant waits until its last status is acknowledged
#: before it exits; then it reads their logs)
CLOSING_STATUS_WAIT_S = 1.0

#: which of the run's words each process says (the container holds both nodes)
SPEAKERS = {"recorder": ("recorder",), "plant": ("plant",), "container": announce.RunEvents.SOURCES}


#: bytes a recorded run's bag takes per tick: the soak's bag (tests/bench/README.md: 41.7 MB
#: for 42 858 ticks, 973 bytes a tick: ten per-tick topics, their re-sends, the reference
#: and feedforward windows, the logs), with a 20 % margin
BAG_BYTES_PER_TICK = 1200


class RunExists(DDArmError, FileExistsError):
    """The run directory already holds a bag (the recorder, like rosbag2, would refuse it)."""


@dataclass
class LaunchResult:
    exit_code: int
    bag: Path | None
    failed_node: str | None
    wall_time_s: float
    domain_id: int
    cpu_s: dict[str, float | None] | None = None  # CPU time of each process (rusage when reaped)
    cpu_running_s: dict[str, float | None] | None = None  # the same from "graph ready" on
    coverage: announce.Coverage | None = None  # the recorder's closing status (not complete: ticks missing)
    summary: announce.PlantSummary | None = None  # the plant's closing status (realtime: command freshness)


class Launcher:
    def __init__(
        self,
        scenario_path: Path,
        run_dir: Path,
        *,
        layout: Layout | None = None,
        record: bool = True,
        domain_id: int | None = None,
        localhost_only: bool = True,
        quiet: bool = False,
        out=sys.stdout,
        command_prefix: dict[str, list[str]] | None = None,
        stall_timeout_s: float = STALL_TIMEOUT_S,
        external: tuple[str, ...] = (),
        startup_timeout_s: float | None = None,
        realtime: bool = False,
        node_params: dict[str, dict] | None = None,
        check_progress: Callable[[int, int], None] | None = None,
        view_port: int | None = None,
    ) -> None:
        """``layout``: one of LAYOUTS (node_parameters; None: ``default_layout``).
        ``node_params``: node -> parameters set over the scenario's (e.g. ``{"plant":
        {"qos": "reliable"}}``; checked against the nodes' declarations like every
        parameter). ``command_prefix``: per process name (plant, servos, recorder, ...), a
        command its argv is run under, e.g. ``["ip", "netns", "exec", "host_b"]``.
        ``stall_timeout_s``: a run whose simulated time has not moved for this long is
        stopped (exit status 1). ``external``: joints commanded by a controller the
        launcher does not start or stop (ddarm_control/OWN_CONTROLLER.md); the plant holds tick 0
        until it answers, for ``startup_timeout_s`` (the plant's default when None).
        ``realtime``: the plant steps on the wall clock with each joint's latest command
        (for controllers that are not lockstep-aware); the run ends with the commands'
        freshness (fresh, stale, missing; age p50/p99). ``check_progress``: that of the
        reference's check (load_scenario). ``view_port``: a live view there (foxglove_view)."""
        self.scenario_path = Path(scenario_path)
        self.run_dir = Path(run_dir)
        self.bag = self.run_dir / "bag" if record else None
        if self.bag is not None and self.bag.exists():  # the recorder would refuse it
            raise RunExists(
                f"{self.bag} exists: a run directory holds one run's bag (choose another --run-dir, or remove it)"
            )
        # errors before any process starts; the bag's room before the reference is checked
        self.scenario = load_scenario(self.scenario_path, room=self._bag_room, progress=check_progress)
        layout = layout or default_layout(realtime)
        if layout not in LAYOUTS:
            raise ValueError(f"layout {layout!r}: one of {LAYOUTS}")
        if layout == "container" and command_prefix:
            raise ValueError("a container is one process: no per-process command prefix")
        self.layout = layout
        self.external = tuple(external)
        self.startup_timeout_s = startup_timeout_s
        self.realtime, self.view_port = realtime, view_port
        self.node_params = node_params or {}
        self.domain_id, self.lease = domain_for(domain_id)  # a claimed one is released when the run ends
        self.localhost_only = localhost_only
        self.env = graph_env(self.domain_id, localhost_only)
        # the nodes' own log files (rcl's) go with the run, not to ~/.ros/log
        self.env["ROS_LOG_DIR"] = str(self.run_dir / "logs" / "ros")
        self.quiet = quiet
        self.out = out
        self.procs: list[GraphProcess] = []
        self.command_prefix = command_prefix or {}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self.interrupted: list[int] = []  # the signals that asked the run to stop
        self.stall_timeout_s = stall_timeout_s
        # what the run's recorder and plant say: from their latched statuses, or (a command
        # prefix runs them where the launcher has no view of DDS) from their logs' lines
        self.events = announce.RunEvents(
            on_progress=lambda t: self._say(f"[launch] simulated {t} / {self.scenario.duration_s:g} s")
        )
        self.events_from_logs = bool(self.command_prefix)

    def _say(self, text: str) -> None:
        with self._lock:
            print(text, file=self.out, flush=True)

    def _start(self, package: str, executable: str, name: str, extra: list[str], params_file: Path) -> None:
        argv = [
            *self.command_prefix.get(name, []),
            str(executable_path(package, executable)),
            "--ros-args",
            "--params-file",
            str(params_file),
            *extra,
        ]
        proc = GraphProcess(argv, self.env, self.run_dir / "logs" / f"{name}.log", name)
        self.procs.append(proc)
        threading.Thread(target=proc.follow_log, args=(lambda line: self._relay(proc, line),), daemon=True).start()

    def _relay(self, proc: GraphProcess, line: str) -> None:
        """One line of a node's log: shown with its name (progress lines as the events
        have them), and heard for the run's events where their statuses cannot be."""
        if self.events_from_logs:
            for source in SPEAKERS.get(proc.name, ()):
                self.events.hear(source, line)
        if announce.PROGRESS in line:
            return
        if announce.HOLDING in line or announce.CANNOT_START in line:  # what the start waits for
            self._say(f"[{proc.name}] " + line.split("]: ", 1)[-1])
        elif not self.quiet:
            self._say(f"[{proc.name}] {line}")

    def _bag_room(self, scenario: Scenario, source: str) -> None:
        if self.bag is not None:
            check_room(
                scenario,
                source,
                BAG_BYTES_PER_TICK,
                f"its bag, written to {self.bag},",
                available=free_disk_bytes(self.run_dir),
                resource="disk",
            )

    def run(self) -> LaunchResult:
        t0 = time.monotonic()
        (self.run_dir / "logs").mkdir(parents=True, exist_ok=True)
        params = node_parameters(self.scenario, self.scenario_path, self.bag, self.layout, self.external)
        for node, values in self.node_params.items():
            params.setdefault(node, {}).update(values)
        check_against_declarations(params)
        record_servo_states(params)
        if self.startup_timeout_s is not None:
            params["plant"]["startup_timeout_s"] = float(self.startup_timeout_s)
        if self.realtime:
            params["plant"]["mode"] = "realtime"  # no flow control: the wall clock leads
            params["plant"].pop("recorder_window_ticks", None)
            if "recorder" in params:  # a command answers the state it got: not every tick has one
                params["recorder"]["coverage_topics"] = [
                    t for t in params["recorder"]["tick_topics"] if not t.endswith("/command")
                ]
        pfile = self.run_dir / "params.yaml"
        pfile.write_text(yaml.safe_dump({n: {"ros__parameters": p} for n, p in params.items()}))
        kept = self.run_dir / "scenario.yaml"  # the scenario as run, beside its bag
        if self.scenario_path.resolve() != kept.resolve():
            kept.write_text(self.scenario_path.read_text())
        self._say(
            f"[launch] scenario {self.scenario.name}: domain {self.domain_id}, "
            f"discovery {'localhost only' if self.localhost_only else 'NETWORK (open)'}, "
            f"{LAYOUT_WORDS[self.layout]}"
        )
        previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
        interrupted = self.interrupted
        for sig in previous:
            signal.signal(sig, self._interrupt)
        failed = None
        stalled = False
        code = 0
        watch, marked = None, list[float | None]()
        try:
            if not self.events_from_logs:  # subscribed before any node starts
                from ddarm_sim.runs.status_watch import StatusWatch

                watch = StatusWatch(self.events, self.domain_id, self.env)
            if self.layout == "container":
                self._start_container(pfile)
            else:
                if self.bag is not None:
                    self._start("ddarm_sim", "recorder", "recorder", [], pfile)
                    self._wait_for_recorder(self.procs[-1])
                self._start_nodes(pfile)
            plant = self.procs[-1]  # the plant's process (the container's)
            reported: set[str] = set()
            while not self._stop.is_set():
                if not plant.alive():
                    if plant.returncode != 0:
                        failed, code = plant.name, 1
                    break
                started = self.events.graph_ready.is_set()
                if started and not marked:  # the run's own CPU from here (without the start-up)
                    marked = [p.mark_cpu() for p in self.procs]
                if started and time.monotonic() - self.events.progress_at > self.stall_timeout_s:
                    self._say(
                        f"[launch] no progress for {self.stall_timeout_s:g} s wall (the plant's "
                        f"simulated time has not moved): stopping the run; where each process "
                        f"was is in its log ({self.run_dir / 'logs'})"
                    )
                    dump_stacks(self.procs, announce.STACK_DUMP_SIGNAL)
                    stalled, code = True, 1
                    break
                for proc in self.procs:
                    if proc is not plant and not proc.alive() and not started:
                        failed, code = proc.name, 1  # died before the run began: abort
                        self._stop.set()
                        break
                    if proc is not plant and not proc.alive() and proc.name not in reported:
                        # the plant faults that node's joints (u = 0) and the run goes on;
                        # the launcher names it now and exits non-zero at the end
                        reported.add(proc.name)
                        failed, code = failed or proc.name, 1
                        self._say(
                            f"[launch] node {proc.name} died (exit {proc.returncode}); "
                            f"the run goes on, exit status will be 1"
                        )
                time.sleep(0.05)
            if interrupted:
                code = 128 + interrupted[0]  # 130 SIGINT, 143 SIGTERM, 129 SIGHUP
        finally:
            self._shutdown()
            summary, coverage = self._closing_statuses()  # while the watch still hears them
            if watch is not None:
                watch.close()
            for sig, handler in previous.items():
                signal.signal(sig, handler)
        cpu = {p.name: p.cpu_s for p in self.procs}
        if self.lease is not None:
            self.lease.release()
        if failed and not stalled:
            rc = next(p.returncode for p in self.procs if p.name == failed)
            self._say(f"[launch] node {failed} died (exit {rc}); see {self.run_dir / 'logs' / (failed + '.log')}")
        wall = time.monotonic() - t0
        if coverage is not None:
            short = coverage.ending_before(None if self.realtime else summary)
            code = code or (1 if short is not coverage else 0)
            coverage = short
            self._say(f"[launch] recorder: {coverage.text}")  # every tick recorded, or which are not
        if summary is not None and self.realtime:
            self._say(f"[launch] plant: {summary.text()}")  # the commands' freshness
        RunFacts(self.scenario.name, self.layout, self.external, self.realtime, bool(interrupted), code).write(
            self.run_dir
        )
        self._say(f"[launch] done in {wall:.1f} s wall" + (f"; bag {self.bag}" if self.bag else ""))
        running = {p.name: p.cpu_since_mark for p in self.procs}
        return LaunchResult(code, self.bag, failed, wall, self.domain_id, cpu, running, coverage, summary)

    def _interrupt(self, signum: int, frame) -> None:
        self.interrupted.append(signum)
        self._stop.set()

    def _closing_statuses(self) -> tuple[announce.PlantSummary | None, announce.Coverage | None]:
        """The plant's summary and the recorder's coverage, as their closing statuses said
        them, else (lost with a process that ended at once, or unheard: a command prefix) as
        their logs say them."""
        speakers = {source: p for p in self.procs for source in SPEAKERS.get(p.name, ())}
        finished = "plant" in speakers and speakers["plant"].returncode == 0 and not self.interrupted
        if not self.events_from_logs:  # a plant stopped or failed says no summary: not waited for
            self.events.wait_for_end(finished, "recorder" in speakers, CLOSING_STATUS_WAIT_S)
        for source, proc in speakers.items():
            self.events.hear_last_words(source, proc.log())
        return self.events.summary, self.events.coverage

    def _wait_for_recorder(self, recorder: GraphProcess) -> None:
        """Until the recorder says it is ready (its subscriptions exist), it ends, or
        RECORDER_READY_TIMEOUT_S (then the others start anyway: the plant holds tick 0
        until the recorder is recording)."""
        deadline = time.monotonic() + RECORDER_READY_TIMEOUT_S
        while not self.events.recorder_ready.wait(0.05):
            if not recorder.alive() or self._stop.is_set():
                return
            if time.monotonic() > deadline:
                self._say(
                    f"[launch] the recorder has not said it is ready within {RECORDER_READY_TIMEOUT_S:g} s: "
                    "starting the other nodes"
                )
                return

    def _start_nodes(self, pfile: Path) -> None:
        """Every node but the recorder, one process each (the servos composed or not);
        the plant last."""
        self._start("ddarm_control", "trajectory", "trajectory", [], pfile)
        self._start("ddarm_sim", "state_publisher", "state_publisher", [], pfile)
        self._start("ddarm_control", "feedforward", "feedforward", [], pfile)
        own = own_servo_joints(self.scenario, self.external)
        if self.layout == "composed" and own:
            self._start("ddarm_control", "servos", "servos", [], pfile)
        elif own:
            for joint in own:
                self._start("ddarm_control", "servo", f"servo_{joint}", ["-r", f"__node:=servo_{joint}"], pfile)
        for name, _ in controller_nodes(self.scenario):
            self._start("ddarm_control", "controller", name, ["-r", f"__node:={name}"], pfile)
        self._before_plant(pfile)
        self._start("ddarm_sim", "plant", "plant", [], pfile)

    def _start_container(self, pfile: Path) -> None:
        self._before_plant(pfile)
        self._start("ddarm_sim", "container", "container", [], pfile)

    def _before_plant(self, pfile: Path) -> None:
        """The live view, if asked (not in the lockstep); the word to an external controller."""
        if self.view_port is not None:
            network = not self.localhost_only
            self._start("ddarm_sim", "foxglove_view", "foxglove_view", view_arguments(self.view_port, network), pfile)
            self._say(f"[launch] {where(self.view_port, network)}")
        if self.external:
            self._say(
                f"[launch] waiting for your controller of {', '.join(self.external)} (domain "
                f"{self.domain_id}): it answers each /joint_states with a ddarm_msgs/JointCommand on "
                + ", ".join(f"/ddarm/{j}/command" for j in self.external)
            )

    def _shutdown(self) -> None:
        """Stop every node: the plant and controllers first, the recorder last (it closes
        the bag once the others are gone)."""
        stop_all([p for p in self.procs if p.name != "recorder"], timeout=10.0)
        stop_all([p for p in self.procs if p.name == "recorder"], timeout=10.0)


def launch(scenario_path: Path, run_dir: Path, **kw) -> LaunchResult:
    return Launcher(scenario_path, run_dir, **kw).run()
