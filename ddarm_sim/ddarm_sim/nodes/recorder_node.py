"""The recorder node: topics to a rosbag2-compatible MCAP bag (``ddarm record``).

Subscribes (raw, the CDR bytes exactly as received) to the topics in ``topics``
("name:pkg/msg/Type"; their QoS is known so they are subscribed before their
publishers exist) and, with ``all_topics``, to every other topic it discovers.
Log time (``sim_time``, as ``ddarm launch`` records): for /clock and the per-tick topics
(``tick_topics``) the message's own stamp (std_msgs/Header.stamp, /clock's time), so a
replay re-publishes every tick at its own time relative to /clock; any other message the
last /clock (its stamp may be wall-clock time: /rosout, /parameter_events).
Without ``sim_time`` (``ddarm record``): the receive time, for every message.
With ``sim_time``, after each batch it publishes on /ddarm/recorder/progress the stamp of
the latest /joint_states written (the lockstep plant's flow control: the plant does not
run more than its ``recorder_window_ticks`` ahead, so no per-tick message is dropped from
a full queue when this low-priority process falls behind). Its latched status
(/ddarm/recorder/status) says "recorder ready" once its subscriptions exist and
"recording" once each ``ready_topics`` topic has delivered a message.
Flushes every ``flush_period_s`` (a killed recorder loses at most that); a long recording
is split into files of ``max_file_duration_s`` of log time each. On SIGINT or
SIGTERM it takes every message still pending, then closes the bag. The topic specs are
checked before the bag is created: a bad one leaves no bag directory behind.
"""

from __future__ import annotations

import functools
import os
import sys
import time
from pathlib import Path

from builtin_interfaces.msg import Time
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from ddarm_control.graph import announce
from ddarm_control.graph.conversions import get_message
from ddarm_control.graph.intra_process import GraphNode
from ddarm_control.graph.parameters import declare_parameters
from ddarm_control.graph.run import dump_stacks_on_signal
from ddarm_control.graph.status import StatusReporter
from ddarm_control.graph.topics import (
    CLOCK,
    JOINT_STATES,
    LATCHED_READER_DEPTH,
    RECORDER_PROGRESS,
    progress_qos,
    publisher_qos,
    shown,
)
from ddarm_sim.graph.node_parameters import RECORDER_PARAMETERS as PARAMETERS
from ddarm_sim.recording.schemas import qos_dict, qos_profiles_yaml
from ddarm_sim.recording.tick_coverage import TickCoverage, stamp_ns
from ddarm_sim.recording.writer import BagWriter

#: the recorder is off the critical path: it wakes at most every BATCH_S and takes what
#: has arrived (queue depth 1000 per topic covers far more than that)
BATCH_S = 0.01
#: the recorder's Python thread (taking messages, writing the bag) runs at this lower
#: CPU priority, set after the node exists: the DDS threads, created with the node, keep
#: the normal priority and move every message into the reader queues (1000 per topic) at
#: once, while the bag writing yields the 2 cores to the lockstep's plant and servos.
#: Measured on the bench: graph with servos composed 0.70x -> 0.85x real time. (Niced
#: before rclpy.init, the DDS threads were niced too, and under heavy load -- another
#: graph on the same cores -- their shared-memory queue overflowed: 54 ticks missing.)
#: On Linux the nice value is per thread. Override with DDARM_RECORDER_NICE.
NICENESS = 10
#: the progress is published after every batch it changed in, and at least this often (s)
PROGRESS_PERIOD_S = 0.5
#: ASSUMPTION: a per-tick message's stamp (or /clock's) is its log time only within this
#: much simulated time of the last /clock. The graph's own are within a few ticks of it
#: (the plant publishes /clock with each tick, and a queue of 1000 holds 1 s at 1 kHz);
#: a stamp further off is a malformed or foreign message's, which would otherwise give
#: the bag a bogus span (and a split file, or "ticks missing", per wild stamp)
STAMP_TRUST_NS = 10_000_000_000
#: topics not the graph's own that are published reliable (ROS's)
RELIABLE = {"/rosout", "/parameter_events"}


def _name(policy) -> str:
    return policy.name.lower()


def _hash_text(type_hash) -> str:
    value = getattr(type_hash, "value", b"")
    version = getattr(type_hash, "version", 1)
    return f"RIHS{version:02d}_{bytes(value).hex()}" if value else ""


def installed_type_hash(type_name: str) -> str:
    """The RIHS01 hash of ``pkg/msg/Type`` from its installed type description
    (share/pkg/msg/Type.json, written by rosidl), "" when there is none."""
    import json

    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    pkg, kind, name = type_name.split("/")
    try:
        text = (Path(get_package_share_directory(pkg)) / kind / f"{name}.json").read_text()
        return json.loads(text)["type_hashes"][0]["hash_string"]
    except (PackageNotFoundError, OSError, ValueError, KeyError, IndexError):
        return ""


def channel_metadata(name: str, type_name: str, publishers: list) -> tuple[str, str]:
    """A channel's offered QoS (rosbag2's YAML) and type hash: what the topic's publishers
    report (``get_publishers_info_by_topic``); when they are already gone (a status sent
    while its node shuts down can reach the recorder after the node has left), the QoS the
    graph publishes the topic with and the hash of the installed message type."""
    profiles = [qos_dict(_name(i.qos_profile.reliability), _name(i.qos_profile.durability)) for i in publishers]
    type_hash = _hash_text(publishers[0].topic_type_hash) if publishers else ""
    if not profiles:
        graph = publisher_qos(name)
        profiles = [qos_dict(_name(graph.reliability), _name(graph.durability))] if graph else []
    return qos_profiles_yaml(profiles), type_hash or installed_type_hash(type_name)


class RecorderNode(GraphNode):
    def __init__(self) -> None:
        # no /rosout: the recorder records the graph's logs, not its own (and it logs its closing
        # line after SIGINT has shut the context down)
        super().__init__("recorder", enable_rosout=False)
        p = declare_parameters(self, PARAMETERS)
        if not p["output"]:
            raise ValueError("parameter output (the bag directory) is required")
        specs = [spec.partition(":")[::2] for spec in p["topics"]]
        for name, type_name in specs:  # every spec valid before the bag exists
            try:
                get_message(type_name)
            except (ValueError, ImportError, AttributeError) as exc:
                raise ValueError(f"topic spec {name}:{type_name}: not a message type ({exc!r})") from exc
        self.bag = BagWriter(Path(p["output"]), split_s=p["max_file_duration_s"])
        self.subscribed: dict[str, str] = {}
        self.unrecordable: set[str] = set()  # topics whose type this machine cannot load
        self.stamped: dict[str, bool] = {}  # topic -> its type starts with a stamp
        self.raw_subscriptions: list = []  # (topic, Subscription), taken by spin_recorder
        self.sim_ns: int | None = 0 if p["sim_time"] else None
        self.p = p
        self.stop_requested = False
        for name, type_name in specs:
            self._subscribe(name, type_name)
        self.waiting_for = set(p["ready_topics"])
        self.per_tick = set(p["tick_topics"])
        self.covered = set(p["coverage_topics"]) or self.per_tick
        self.coverage = (
            TickCoverage(int(round(p["tick_period_s"] * 1e9))) if p["tick_period_s"] > 0 and self.per_tick else None
        )
        self.status = StatusReporter(self, "recorder")
        self.written_ns = -1  # stamp of the latest /joint_states written
        self.progress = (
            self.create_publisher(Clock, RECORDER_PROGRESS, progress_qos()) if self.sim_ns is not None else None
        )
        self.progress_sent: tuple[int, float] = (-1, 0.0)  # (stamp, monotonic time)
        self.next_flush = self.next_discovery = time.monotonic()
        self.status.announce(f"{announce.RECORDER_READY}: {self.bag.path}")
        if not self.waiting_for:
            self.status.announce_state(f"{announce.RECORDING}: no ready topics to wait for")

    def _qos_for(self, name: str) -> QoSProfile:
        graph = publisher_qos(name)  # the graph's own topics: as their nodes publish them
        if graph is not None:
            return QoSProfile(
                history=HistoryPolicy.KEEP_LAST,
                # latched: room for other publishers' messages beside the graph's own window, which
                # is sent once (in a depth-10 queue a flood pushed it out: no reference in the bag)
                depth=LATCHED_READER_DEPTH if graph.durability == DurabilityPolicy.TRANSIENT_LOCAL else 1000,
                reliability=graph.reliability,
                durability=graph.durability,
            )
        reliability = ReliabilityPolicy.RELIABLE if name in RELIABLE else ReliabilityPolicy.BEST_EFFORT
        infos = self.get_publishers_info_by_topic(name)
        if infos and name not in RELIABLE:
            reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
            reliability = ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT
            if all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos):
                return QoSProfile(
                    history=HistoryPolicy.KEEP_LAST,
                    depth=LATCHED_READER_DEPTH,
                    reliability=reliability,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL,
                )
        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=reliability, durability=DurabilityPolicy.VOLATILE
        )

    def _subscribe(self, name: str, type_name: str) -> None:
        if name in self.subscribed:
            return
        msg_type = get_message(type_name)
        self.subscribed[name] = type_name
        first = next(iter(msg_type.get_fields_and_field_types().values()), "")
        self.stamped[name] = first in ("std_msgs/Header", "builtin_interfaces/Time")
        sub = self.create_subscription(
            msg_type, name, functools.partial(self.on_message, name), self._qos_for(name), raw=True
        )
        self.raw_subscriptions.append((name, sub))

    def publish_progress(self) -> None:
        """The latest /joint_states written, when it moved or every PROGRESS_PERIOD_S."""
        now = time.monotonic()
        if (
            self.progress is None
            or self.written_ns < 0
            or (self.written_ns == self.progress_sent[0] and now - self.progress_sent[1] < PROGRESS_PERIOD_S)
        ):
            return
        sec, nanosec = divmod(self.written_ns, 1_000_000_000)
        self.progress.publish(Clock(clock=Time(sec=sec, nanosec=nanosec)))
        self.progress_sent = (self.written_ns, now)

    def housekeeping(self) -> None:
        """Between takes: progress for the plant, the bag flushed and new topics
        subscribed on their periods."""
        self.publish_progress()
        now = time.monotonic()
        if now >= self.next_flush:
            self.bag.flush()
            self.next_flush = now + self.p["flush_period_s"]
        if self.p["all_topics"] and now >= self.next_discovery:
            self.discover()
            self.next_discovery = now + self.p["discovery_period_s"]

    def discover(self) -> None:
        """Subscribe to the topics that appeared (``topics.shown``: not hidden ones, but an
        action's feedback and status); a topic whose type cannot be had here (a package
        this machine lacks) is left out, said once on the status: never a crash."""
        for name, types in self.get_topic_names_and_types():
            if not shown(name) or name == RECORDER_PROGRESS or name in self.subscribed or name in self.unrecordable:
                continue
            if types:
                try:
                    self._subscribe(name, types[0])
                except Exception as exc:  # an unknown type, a type rclpy cannot subscribe to
                    self.unrecordable.add(name)
                    self.status.report(self.status.WARN, f"not recording {name} ({types[0]}): {exc}")

    def _register(self, name: str) -> None:
        """The topic's channel, at its first message."""
        qos_yaml, type_hash = channel_metadata(name, self.subscribed[name], self.get_publishers_info_by_topic(name))
        self.bag.add_topic(name, self.subscribed[name], qos_yaml, type_hash)

    def on_message(self, name: str, data: bytes, info: dict) -> None:
        """One message into the bag. Nothing a publisher sends can end the recording: a
        message whose bytes hold no trusted stamp is kept at the last /clock's time, and
        anything else that goes wrong with one message is counted and reported on the
        status (that message not recorded), and the recorder goes on."""
        try:
            self._record(name, data, info)
        except Exception as exc:  # one message must never cost the run its bag
            self.status.refuse("message", f"{len(data)} bytes not recorded: {exc!r}", subject=name)

    def _untrusted(self, name: str, ns: int | None, sim_ns: int) -> None:
        """A per-tick message (or /clock) whose stamp cannot be its log time (``_record``
        trusts a valid time within STAMP_TRUST_NS of the last /clock): said."""
        why = (
            "holds no valid stamp"
            if ns is None
            else (
                f"is stamped {ns * 1e-9:.9g} s, more than {STAMP_TRUST_NS * 1e-9:g} s from the last /clock "
                f"({sim_ns * 1e-9:.9g} s)"
            )
        )
        self.status.refuse("stamp", f"a message that {why}: kept at the last /clock's time", subject=name)

    def _record(self, name: str, data: bytes, info: dict) -> None:
        if name not in self.bag.topics:
            self._register(name)
        sim_ns = self.sim_ns
        stamp = None
        if sim_ns is None:  # wall time: the time it came
            log_ns = info.get("received_timestamp") or time.time_ns()
            if self.coverage is not None and name in self.covered:
                stamp = stamp_ns(data)
        else:  # simulated time: a per-tick message's own stamp (and /clock's), else the last /clock's
            if (name in self.per_tick and self.stamped[name]) or name == CLOCK:
                stamp = stamp_ns(data)  # the log time if it can be: a valid time near the last /clock
                if stamp is None or not -STAMP_TRUST_NS <= stamp - sim_ns <= STAMP_TRUST_NS:
                    self._untrusted(name, stamp, sim_ns)
                    stamp = None
            if stamp is not None and name == CLOCK:
                self.sim_ns = stamp
            log_ns = sim_ns if stamp is None else stamp
        self.bag.write(name, data, log_ns)
        if stamp is not None:
            if name == JOINT_STATES and stamp > self.written_ns:  # the plant's flow control: its own states only
                self.written_ns = stamp
            if self.coverage is not None and name in self.covered:
                self.coverage.add(name, stamp)
        if self.waiting_for and name in self.waiting_for:
            self.waiting_for.discard(name)
            if not self.waiting_for:
                self.status.announce_state(f"{announce.RECORDING}: every ready topic delivers")

    def destroy_node(self) -> None:
        self.bag.close()
        ticks = self.coverage.span() if self.coverage is not None else None
        closing = announce.Coverage(
            bag=str(self.bag.path),
            messages=sum(t.count for t in self.bag.topics.values()),
            complete=self.coverage is not None and self.coverage.complete,
            text=self.coverage.summary() if self.coverage is not None else "no per-tick topics",
            first_tick=None if ticks is None else ticks[0],
            last_tick=None if ticks is None else ticks[1],
        )
        self.status.announce_state(closing.line(), **closing.values())
        super().destroy_node()


def spin_recorder(node: RecorderNode) -> None:
    """Wait on every subscription at once and take all ready messages.

    A full executor pass per message (SingleThreadedExecutor.spin_once) cost ~150 us
    of CPU, 76 % of the recorder's time in py-spy; the EventsExecutor fails on raw
    subscriptions. Flushing and discovery run from this loop too.
    """
    from contextlib import ExitStack

    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

    ctx = node.context
    while ctx.ok() and not node.stop_requested:
        subs = list(node.raw_subscriptions)
        if not subs:  # nothing discovered yet: rcl refuses empty waits
            time.sleep(0.05)
        else:
            with ExitStack() as stack:
                for _, sub in subs:
                    stack.enter_context(sub.handle)
                handle = ctx.handle
                assert handle is not None  # ctx.ok()
                stack.enter_context(handle)
                wait_set = _rclpy.WaitSet(len(subs), 0, 0, 0, 0, 0, handle)
                wait_set.clear_entities()
                for _, sub in subs:
                    wait_set.add_subscription(sub.handle)
                wait_set.wait(50_000_000)
            time.sleep(BATCH_S)  # let more messages arrive: one wake-up takes them all
        take_pending(node, subs)
        node.housekeeping()


def take_pending(node: RecorderNode, subs: list) -> int:
    """Take every message waiting in the subscriptions' queues; how many."""
    n = 0
    for name, sub in subs:
        while True:
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, True)
            if taken is None:
                break
            node.on_message(name, *taken)
            n += 1
    return n


def main(args=None) -> int:
    """SIGINT and SIGTERM end the loop (not the ROS context): the messages still pending
    are taken and written before the bag is closed."""
    import signal

    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    stopping: list[int] = []

    # a signal while the node is being built (just after its "recorder ready", say) is
    # kept for when it exists: raising there left its bag open, never closed
    def stop(signum, frame) -> None:
        stopping.append(signum)
        if node is not None:
            node.stop_requested = True

    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, stop)
    from ddarm_control.graph.run import stop_signalled

    if stop_signalled():  # signalled while it started (nodes/entry.py): nothing recorded yet
        rclpy.try_shutdown()
        return 0
    dump_stacks_on_signal()
    try:
        node = RecorderNode()
        node.stop_requested = bool(stopping)  # signalled while it was built: close at once
        os.nice(int(os.environ.get("DDARM_RECORDER_NICE", NICENESS)))  # this thread only
        spin_recorder(node)
        take_pending(node, list(node.raw_subscriptions))  # what came meanwhile
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
