"""The graph's own floors (bench rows ``floor_middleware`` and ``floor_in_process``): the
lockstep exchange of one tick, with no work, so each layout can be judged against what
its transport costs.

Per tick, as in the graph: one sensor_msgs/JointState of the six joints out, six
ddarm_msgs/JointCommand back (one per joint, stamped with the state's stamp and carrying
its tick), best effort (the per-tick QoS, ``tick_qos``); the next state goes out when all
six commands of the tick are in. No physics, no law, no recorder.

- ``middleware_floor``: two rclpy processes over DDS with the launch's Fast DDS profile
  (``graph_env``: UDP on the loopback, no shared memory), each spinning the
  EventsExecutor as the nodes do (``run_node``'s loop): the floor of the composed and
  separate layouts.
- ``in_process_floor``: two GraphNodes in one process through the container's
  hand-over (``IntraProcess``): the floor of the container layout.
- ``realtime_floor``: the same two processes on the wall clock, as ``--realtime`` with a
  controller outside the graph runs them: the plant's side publishes a state every 1 ms
  period of a timer and takes the commands DDS has received at the next period (as the
  realtime plant does: ``create_tick_subscription(..., when_asked=True)``, a command
  arriving when DDS received it), counting them as ``RealtimeDriver`` does (fresh:
  arrived since the previous period; stale: an older one); the floor of the realtime
  rows with an external controller.

Run alone: ``python tests/bench/floors.py [--seconds 5]``; ``--container-budget [--runs N]
[--plot PNG]`` measures, one after the other, what half the in-process floor's speed (the
container's target in tests/bench/README.md) leaves a tick, what the plant's step alone
takes, and what the container takes with and without its bag.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

NAMES = [f"joint_{i}" for i in range(1, 7)]
PERIOD_NS = 1_000_000  # 1 kHz, the graph's rate
#: a state not answered in this long is sent again (best effort may drop a message; the
#: plant's resend_timeout_s is the same 10 ms)
RESEND_S = 0.01


class _Plant:
    """The plant's side: publish the state of tick k, advance when six commands of k are in."""

    def __init__(self, node, ticks: int) -> None:
        from sensor_msgs.msg import JointState

        from ddarm_control.graph.topics import JOINT_STATES, command_topic, tick_qos
        from ddarm_msgs.msg import JointCommand

        self.ticks, self.tick, self.have = ticks, 0, set()
        self.msg = JointState(name=NAMES, position=[0.0] * 6, velocity=[0.0] * 6, effort=[0.0] * 6)
        self.pub = node.create_publisher(JointState, JOINT_STATES, tick_qos("best_effort"))
        for i, name in enumerate(NAMES):
            node.create_subscription(
                JointCommand, command_topic(name), lambda m, i=i: self.on_command(i, m), tick_qos()
            )
        self.sent_at = 0.0
        self.started_at: float | None = None

    def send(self) -> None:
        self.msg.header.stamp.sec, self.msg.header.stamp.nanosec = divmod(self.tick * PERIOD_NS, 1_000_000_000)
        self.pub.publish(self.msg)
        self.sent_at = time.monotonic()

    def on_command(self, i: int, msg) -> None:
        if msg.tick != self.tick or i in self.have:
            return
        self.have.add(i)
        if len(self.have) == 6:
            if self.started_at is None:
                self.started_at = time.monotonic()  # from the first answered tick: discovery is not counted
            self.tick += 1
            self.have.clear()
            if self.tick <= self.ticks:
                self.send()

    @property
    def done(self) -> bool:
        return self.tick > self.ticks


class _Servos:
    """The servos' side: answer each state with six commands stamped for its tick."""

    def __init__(self, node) -> None:
        from sensor_msgs.msg import JointState

        from ddarm_control.graph.topics import JOINT_STATES, command_topic, tick_qos
        from ddarm_msgs.msg import JointCommand

        self.pubs = [node.create_publisher(JointCommand, command_topic(n), tick_qos()) for n in NAMES]
        self.cmds = [JointCommand(joint_name=n) for n in NAMES]
        node.create_subscription(JointState, JOINT_STATES, self.on_state, tick_qos("best_effort"))

    def on_state(self, msg) -> None:
        stamp = msg.header.stamp
        tick = (stamp.sec * 1_000_000_000 + stamp.nanosec) // PERIOD_NS
        for pub, cmd in zip(self.pubs, self.cmds):
            cmd.header.stamp, cmd.tick, cmd.voltage = stamp, tick, 0.0
            pub.publish(cmd)


def _spin(nodes, until, between=None) -> None:
    """run_node's loop: the EventsExecutor, spin_once, ``between`` first."""
    from rclpy.experimental import EventsExecutor

    executor = EventsExecutor(context=nodes[0].context)
    for node in nodes:
        executor.add_node(node)
    try:
        while not until():
            busy = between() if between is not None else False
            executor.spin_once(timeout_sec=0.0 if busy else 0.001)
    finally:
        for node in nodes:
            executor.remove_node(node)
        executor.shutdown()


@contextlib.contextmanager
def _beside_servos():
    """An rclpy context on a fresh domain, with the servos' process (``--servos``) in it."""
    import rclpy

    from ddarm_sim.runs.processes import graph_env, participant_env, pick_domain_id

    env = graph_env(pick_domain_id())
    servos = subprocess.Popen([sys.executable, __file__, "--servos"], env=env)
    context = rclpy.Context()
    try:
        with participant_env(env):
            rclpy.init(args=[], context=context, domain_id=int(env["ROS_DOMAIN_ID"]))
        yield context
    finally:
        rclpy.try_shutdown(context=context)
        servos.terminate()
        servos.wait(10)


def middleware_floor(seconds: float) -> float:
    """Simulated s per wall s of the lockstep exchange between two processes over DDS."""
    import rclpy

    with _beside_servos() as context:
        node = rclpy.create_node("floor_plant", context=context, enable_rosout=False)
        plant = _Plant(node, round(seconds * 1e9 / PERIOD_NS))

        def resend() -> bool:
            if time.monotonic() - plant.sent_at > RESEND_S:
                plant.send()
            return False

        _spin([node], lambda: plant.done, resend)
        wall = time.monotonic() - plant.started_at
        node.destroy_node()
        return seconds / wall


def realtime_floor(seconds: float) -> dict:
    """The exchange on the wall clock: joint-ticks fresh and stale and the commands' age
    at the period that takes them (``Freshness``, the realtime plant's own counts)."""
    from sensor_msgs.msg import JointState

    from ddarm_control.graph.intra_process import GraphNode
    from ddarm_control.graph.topics import JOINT_STATES, command_topic, tick_qos
    from ddarm_control.messages.cdr import JointCommandCdr, JointStateCdr
    from ddarm_msgs.msg import JointCommand
    from ddarm_sim.stepping.realtime import Freshness, histogram_bin, histogram_percentile_ms

    with _beside_servos() as context:
        node = GraphNode("floor_plant", context=context, enable_rosout=False)
        state = JointStateCdr(NAMES)
        zeros = [0.0] * 6
        pub = node.create_publisher(JointState, JOINT_STATES, tick_qos("best_effort"))
        latest: dict[int, float] = {}  # joint -> monotonic time DDS received its command

        def taker(i: int):
            reader = JointCommandCdr(NAMES[i])

            def take(data: bytes, info: dict) -> None:
                reader.read(data)  # read as the plant reads it: its one cost per command
                latest[i] = time.monotonic() - max(0.0, (time.time_ns() - info["received_timestamp"]) * 1e-9)

            return take

        for i, name in enumerate(NAMES):
            node.create_tick_subscription(JointCommand, command_topic(name), taker(i), tick_qos(), when_asked=True)
        counts = Freshness()
        intervals = np.zeros(10_001, dtype=np.int64)  # between periods: the plant's histogram
        ticks = round(seconds * 1e9 / PERIOD_NS)
        run = {"tick": 0, "stepped_at": 0.0, "counted": 0, "cpu_from": 0.0}

        def period() -> None:
            node.take_pending()
            now = time.monotonic()
            if len(latest) == 6:  # every joint has answered once: the run starts
                if not run["counted"]:
                    run["cpu_from"] = time.process_time()
                intervals[histogram_bin(now - run["stepped_at"])] += 1
                for at in latest.values():
                    counts.add_age(now - at)
                    if at > run["stepped_at"]:
                        counts.fresh += 1
                    else:
                        counts.stale += 1
                run["counted"] += 1
            run["stepped_at"] = now
            run["tick"] += 1
            sec, nanosec = divmod(run["tick"] * PERIOD_NS, 1_000_000_000)
            pub.publish(state.encode(sec, nanosec, zeros, zeros, zeros))

        node.create_timer(PERIOD_NS * 1e-9, period)
        _spin([node], lambda: run["counted"] >= ticks)
        cpu = (time.process_time() - run["cpu_from"]) / seconds  # this process's, all its threads
        node.destroy_node()
    total = counts.fresh + counts.stale
    return {
        **counts.figures(),
        "fresh_fraction": counts.fresh / total if total else None,
        "p50_ms": histogram_percentile_ms(intervals, 50),
        "p99_ms": histogram_percentile_ms(intervals, 99),
        "cpu_per_sim_s": {"plant side": cpu},
    }


def _serve_forever() -> None:
    """The servos' process of ``middleware_floor`` (until SIGTERM)."""
    import signal

    import rclpy

    rclpy.init(args=[])
    node = rclpy.create_node("floor_servos", enable_rosout=False)
    _Servos(node)
    stop = []
    signal.signal(signal.SIGTERM, lambda n, f: stop.append(n))
    _spin([node], lambda: bool(stop))


def in_process_floor(seconds: float) -> float:
    """Simulated s per wall s of the lockstep exchange through the container's hand-over."""
    import rclpy

    from ddarm_control.graph.intra_process import GraphNode, IntraProcess, install
    from ddarm_sim.runs.processes import graph_env, participant_env, pick_domain_id

    env = graph_env(pick_domain_id())
    context = rclpy.Context()
    with participant_env(env):
        rclpy.init(args=[], context=context, domain_id=int(env["ROS_DOMAIN_ID"]))
    bus = IntraProcess()
    install(bus)
    try:
        plant_node = GraphNode("floor_plant", context=context, enable_rosout=False)
        servos_node = GraphNode("floor_servos", context=context, enable_rosout=False)
        plant = _Plant(plant_node, round(seconds * 1e9 / PERIOD_NS))
        _Servos(servos_node)
    finally:
        install(None)
    bus.connect()
    plant.send()
    _spin([plant_node, servos_node], lambda: plant.done, lambda: bus.drain(0.02))
    wall = time.monotonic() - plant.started_at
    for node in (plant_node, servos_node):
        node.destroy_node()
    rclpy.try_shutdown(context=context)
    return seconds / wall


def container_budget(seconds: float) -> dict[str, float]:
    """The container target's arithmetic, us a tick, each measured one after the other:
    the in-process floor's tick (``floor``), ``Plant.step`` called from Python with the
    bench scenario's voltages (``step``), and the container's tick with and without its
    bag (``container``, ``container_unrecorded``); half the floor's speed leaves two
    floor ticks for the exchange and all work."""
    import tempfile

    from bench_graph import graph, in_process, scenario_file

    out = {"floor": 1e3 / in_process_floor(seconds)}
    with tempfile.TemporaryDirectory() as d:
        path = scenario_file(seconds, Path(d))
        out["step"] = in_process(path)[2]
        out["container"] = 1e3 / graph(path, "container")["rtf"]
        out["container_unrecorded"] = 1e3 / graph(path, "container", record=False)["rtf"]
    return out


def plot_container_budget(runs: list[dict[str, float]], path: Path) -> None:
    """Each run's bars: the budget (half the floor's speed), what the floor's exchange and
    the plant's step alone take, and the container without and with its bag."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 3.6))
    width = 0.8 / len(runs)
    for i, r in enumerate(runs):
        x = np.arange(4) + (i - (len(runs) - 1) / 2) * width
        first = i == 0
        ax.bar(
            x[0], 2 * r["floor"], width, color="tab:green", label="target: half the floor's speed" if first else None
        )
        ax.bar(x[1], r["floor"], width, color="tab:gray", label="the floor's exchange" if first else None)
        ax.bar(x[1], r["step"], width, bottom=r["floor"], color="tab:blue", label="Plant.step alone" if first else None)
        ax.bar(x[2], r["container_unrecorded"], width, color="tab:orange", label="the container" if first else None)
        ax.bar(x[3], r["container"], width, color="tab:orange")
    ax.set_xticks(range(4), ["budget", "floor + step", "container, no bag", "container, bag"])
    ax.set_ylabel("wall us per simulated tick")
    ax.set_title(f"The container against half its in-process floor ({len(runs)} runs, alternating)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--servos", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--container-budget", action="store_true", help="the container target's arithmetic")
    ap.add_argument("--runs", type=int, default=3, help="with --container-budget: measurements, alternating")
    ap.add_argument("--plot", help="with --container-budget: a bar chart of the runs, to this PNG")
    args = ap.parse_args()
    if args.container_budget:
        runs = []
        for _ in range(args.runs):
            r = container_budget(args.seconds)
            runs.append(r)
            print(
                f"in-process floor {r['floor']:5.1f} us a tick; half its speed leaves {2 * r['floor']:5.1f} us "
                f"for the exchange and all work; Plant.step alone {r['step']:5.1f} us, which leaves "
                f"{2 * r['floor'] - r['step']:5.1f} us for the exchange (the floor's: {r['floor']:5.1f}); "
                f"the container {r['container_unrecorded']:6.1f} us without its bag, {r['container']:6.1f} with it",
                flush=True,
            )
        if args.plot:
            plot_container_budget(runs, Path(args.plot))
        sys.exit(0)
    if args.servos:
        _serve_forever()
        sys.exit(0)
    print(f"pid {os.getpid()}")
    print(f"middleware floor  {middleware_floor(args.seconds):8.2f} x real time")
    print(f"in-process floor  {in_process_floor(args.seconds):8.2f} x real time")
    print(f"realtime floor    {realtime_floor(args.seconds)}")
