"""What every DDArm node shares: topic names, QoS, parameters with bounds, status.

The one place topic names and QoS profiles are defined (the README's table lists
them). ROS-facing only; the laws live in the ROS-free modules.
"""

from __future__ import annotations

import math
import os
import signal
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ddarm_description.params import load_arm_params

#: the arm's joint names (the data file's), the values a joint parameter may take
JOINTS = tuple(load_arm_params().joint_names)

# -- topics ---------------------------------------------------------------------------
JOINT_STATES = "/joint_states"
CLOCK = "/clock"
GROUND_TRUTH = "/ddarm/ground_truth"
DRIVE_STATE = "/ddarm/drive_state"
DISTURBANCE = "/ddarm/disturbance"
REFERENCE = "/ddarm/reference"
FEEDFORWARD = "/ddarm/feedforward"
USER_TRAJECTORY = "/ddarm/joint_trajectory"
#: the arm for viewers (ROS's conventions: robot_state_publisher's topics)
ROBOT_DESCRIPTION = "/robot_description"
TF = "/tf"
TF_STATIC = "/tf_static"
#: the recorder's flow control: the stamp of the latest /joint_states it has written (the
#: lockstep plant of a recorded run stays at most ``recorder_window_ticks`` ahead of it)
RECORDER_PROGRESS = "/ddarm/recorder/progress"


def command_topic(joint_name: str) -> str:
    return f"/ddarm/{joint_name}/command"


def servo_state_topic(joint_name: str) -> str:
    return f"/ddarm/{joint_name}/servo_state"


def status_topic(node_name: str) -> str:
    return f"/ddarm/{node_name}/status"


# -- QoS ------------------------------------------------------------------------------
def tick_qos(reliability: str = "best_effort", depth: int = 10) -> QoSProfile:
    """Per-tick traffic (state, commands): keep the last few (``depth``), best effort by
    default; the lockstep plant re-sends a tick's state when a command does not come."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=(ReliabilityPolicy.BEST_EFFORT if reliability == "best_effort" else ReliabilityPolicy.RELIABLE),
        durability=DurabilityPolicy.VOLATILE,
    )


def latched_qos(depth: int = 1) -> QoSProfile:
    """References and their torques, window by window: reliable, and transient local so a late
    joiner gets the latest (``depth``: the last so many)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )


#: a latched topic's subscribers keep this many samples: another publisher's messages on
#: the topic (a flood, or bytes that do not decode) arriving beside the graph's own must
#: not push its window out of a depth-1 queue before it is taken (the servos then waited
#: for it for ever: tests/test_malformed_input.py); the graph's own are taken as they come
LATCHED_READER_DEPTH = 100


def latched_reader_qos() -> QoSProfile:
    """What a subscriber of a latched topic asks for: ``latched_qos`` with room for
    LATCHED_READER_DEPTH samples (a writer's history is still its own depth)."""
    return latched_qos(LATCHED_READER_DEPTH)


def tf_qos() -> QoSProfile:
    """/tf as tf2's broadcasters publish it: reliable, volatile, depth 100."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=100,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )


def event_qos() -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=50,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )


#: statuses a node's status topic keeps for a subscriber that joins late: a start-up's
#: worth (the plant's "graph ready" behind its first faults or refusals, each reported at
#: most MAX_REPORTED times before it is counted only); /rosout keeps 1000 the same way
STATUS_HISTORY = 50


def status_qos() -> QoSProfile:
    """Every node's /ddarm/<node>/status: reliable and transient local (latched), the last
    STATUS_HISTORY kept, so a late subscriber (the launcher, ``ros2 topic echo``) gets
    what the node said last: the recorder's "recording", the plant's "graph ready"."""
    return latched_qos(STATUS_HISTORY)


def progress_qos() -> QoSProfile:
    """The recorder's progress: reliable, so the latest value always arrives (a plant held
    for it would otherwise wait for the next one)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )


def clock_qos() -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=1,
        reliability=ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.VOLATILE,
    )


#: the topics whose publishers are transient local (a late subscriber gets the last message)
LATCHED_TOPICS = (REFERENCE, FEEDFORWARD, ROBOT_DESCRIPTION, TF_STATIC)


def publisher_qos(topic: str) -> QoSProfile | None:
    """The QoS the graph's nodes publish ``topic`` with (default settings), None for a
    topic that is not the graph's. The one table of it: the recorder subscribes with it."""
    if topic in LATCHED_TOPICS:
        return latched_qos()
    if topic == CLOCK:
        return clock_qos()
    if topic == TF:
        return tf_qos()
    if topic == RECORDER_PROGRESS:
        return progress_qos()
    if topic in (JOINT_STATES, GROUND_TRUTH, DRIVE_STATE) or (
        topic.startswith("/ddarm/joint_") and topic.endswith(("/command", "/servo_state"))
    ):
        return tick_qos()
    if topic.startswith("/ddarm/") and topic.endswith("/status"):
        return status_qos()
    if topic in (USER_TRAJECTORY, DISTURBANCE):
        return event_qos()
    return None


def subscriber_qos(topic: str) -> QoSProfile:
    """A subscription that matches the graph's publisher of ``topic`` whatever its QoS:
    transient local for the latched topics (to get the last message), otherwise best
    effort and volatile, which every publisher's QoS accepts (a reliable subscription
    would get nothing from the best-effort per-tick topics)."""
    if topic in LATCHED_TOPICS:
        return latched_qos()
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=1000,
        reliability=ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.VOLATILE,
    )


# -- parameters -----------------------------------------------------------------------
#: the types a parameter without a default value (``Param.default`` None or ``[]``) is
#: declared with: rclpy then knows its type although no value is set
OPTIONAL_TYPES = {
    "double": Parameter.Type.DOUBLE,
    "integer": Parameter.Type.INTEGER,
    "string_array": Parameter.Type.STRING_ARRAY,
}


@dataclass(frozen=True)
class Param:
    """One declared parameter: name, default, unit, description and bounds.

    ``default`` None (a number that may be left unset, e.g. a gain that is designed
    unless given) or ``[]`` (a list of names that may be empty) needs ``type``, one of
    OPTIONAL_TYPES: the parameter is declared with that type and no value (rclpy's
    uninitialised parameter), and the node reads None or ``[]`` when it is not set. No
    sentinel values (-1, ``[""]``, comma-separated strings)."""

    name: str
    default: Any
    description: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    choices: Sequence[str] = ()
    read_only: bool = False
    type: str = ""

    def __post_init__(self) -> None:
        if (self.default is None or self.default == []) and self.type not in OPTIONAL_TYPES:
            raise ValueError(f"parameter {self.name}: no default value needs a type (one of {sorted(OPTIONAL_TYPES)})")

    @property
    def optional(self) -> bool:
        return self.default is None or self.default == []

    @property
    def is_number(self) -> bool:
        if self.type in ("double", "integer"):
            return True
        return isinstance(self.default, (int, float)) and not isinstance(self.default, bool)


class StartupError(ValueError):
    """A node cannot start with the parameters it was given: ``run_node`` prints the
    reason on one line and exits 2 (no traceback), as a CLI does for a bad option."""


class FatalError(Exception):
    """Raised by a callback when the node cannot go on (e.g. the plant's physics failed):
    ``run_node`` ends the process with exit status 1 instead of logging and spinning on."""


def declare_parameters(
    node: Node, params: Sequence[Param], on_update: Callable[[str, Any], None] | None = None
) -> dict[str, Any]:
    """Declare with type, unit, description and bounds; refuse bad updates with a reason.

    Returns the values as a live dict: an accepted update of a parameter that is not
    read-only is written into it (and handed to ``on_update``), so a node that reads its
    parameters from the dict sees every accepted update.
    """
    table = {p.name: p for p in params}
    for p in params:
        text = f"{p.description} [{p.unit}]" if p.unit else p.description
        desc = ParameterDescriptor(description=text, read_only=p.read_only)
        if p.choices:
            desc.additional_constraints = "one of: " + ", ".join(p.choices)
        if p.low is not None and (isinstance(p.default, float) or p.type == "double"):
            desc.floating_point_range = [FloatingPointRange(from_value=float(p.low), to_value=float(p.high), step=0.0)]
        elif p.low is not None and p.is_number:
            desc.integer_range = [IntegerRange(from_value=int(p.low), to_value=int(p.high), step=1)]
        try:
            node.declare_parameter(p.name, OPTIONAL_TYPES[p.type] if p.optional else p.default, desc)
        except ParameterException as exc:  # an override of the wrong type or out of range
            raise StartupError(f"parameter {p.name}: {exc}") from None

    def check(updates) -> SetParametersResult:
        for update in updates:
            spec = table.get(update.name)
            if spec is None:
                continue
            reason = _parameter_problem(spec, update.value)
            if reason:
                return SetParametersResult(successful=False, reason=f"{update.name}: {reason}")
        for update in updates:
            if update.name in table and not table[update.name].read_only:
                values[update.name] = update.value
                if on_update is not None:
                    on_update(update.name, update.value)
        return SetParametersResult(successful=True)

    values = {p.name: _value(node, p) for p in params}
    node.add_on_set_parameters_callback(check)
    for p in params:
        if p.optional and values[p.name] in (None, []):
            continue
        reason = _parameter_problem(p, values[p.name])
        if reason:
            raise StartupError(f"parameter {p.name}: {reason}")
    return values


def _value(node: Node, p: Param) -> Any:
    """The parameter's value; an optional one that is not set: None, or [] for a list."""
    value = node.get_parameter(p.name).value if not p.optional else node.get_parameter_or(p.name).value
    if value is None and p.default == []:
        return []
    return list(value) if p.type == "string_array" and value is not None else value


def _parameter_problem(spec: Param, value: Any) -> str:
    if isinstance(spec.default, bool):
        return "" if isinstance(value, bool) else f"expected a bool, got {value!r}"
    if spec.type == "string_array":
        ok = isinstance(value, (list, tuple)) and all(isinstance(v, str) and v for v in value)
        if not ok:
            return f"expected a list of names, got {value!r}"
        unknown = [v for v in value if spec.choices and v not in spec.choices]
        return f"{unknown} not among {list(spec.choices)}" if unknown else ""
    if spec.is_number:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f"expected a number, got {value!r}"
        if not math.isfinite(value):
            return f"must be finite, got {value!r}"
        if spec.low is not None and not spec.low <= value <= spec.high:
            return f"{value} outside [{spec.low}, {spec.high}] {spec.unit}".rstrip()
    if isinstance(spec.default, str) and spec.choices and value not in spec.choices:
        return f"{value!r} is not one of {list(spec.choices)}"
    if isinstance(spec.default, (list, tuple)) and not isinstance(value, (list, tuple)):
        return f"expected a list, got {value!r}"
    if isinstance(spec.default, (list, tuple)) and value and isinstance(spec.default[0], float):
        bad = [v for v in value if not (isinstance(v, (int, float)) and math.isfinite(v))]
        if bad:
            return f"values must be finite numbers, got {bad}"
    return ""


# -- status ---------------------------------------------------------------------------
#: how many refusals of one kind a node reports before it reports only every 1000th
MAX_REPORTED = 10


#: how long a node ending on an error waits for its statuses to be acknowledged before it
#: exits (``run_node``): the plant's "cannot start" was lost on a loaded machine when it
#: exited at once, and was acknowledged in 1.98-1.99 s when it waited (Fast DDS acknowledges
#: at the writer's heartbeat); 3 s leaves a margin; a normal stop does not wait
FINAL_STATUS_TIMEOUT_S = 3.0


class StatusReporter:
    """Publishes diagnostic_msgs/DiagnosticArray on /ddarm/<node>/status and logs once."""

    OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR

    def __init__(self, node: Node, name: str, qos: QoSProfile | None = None) -> None:
        self.node = node
        self.name = name
        self.pub = node.create_publisher(DiagnosticArray, status_topic(name), qos or status_qos())
        self.counters: dict[str, int] = {}

    def count(self, key: str, n: int = 1) -> int:
        self.counters[key] = self.counters.get(key, 0) + n
        return self.counters[key]

    def refuse(
        self, kind: str, text: str, level: bytes | int = DiagnosticStatus.WARN, subject: str = "", stamp=None
    ) -> None:
        """A refused input of ``kind``, counted; reported (status and log) the first
        MAX_REPORTED times, then every 1000th, so a flood of bad input cannot flood the log."""
        n = self.count(f"refused_{kind}")
        if n <= MAX_REPORTED or n % 1000 == 0:
            what = f"{subject} ({kind}, #{n})" if subject else f"{kind} (#{n})"
            self.report(level, f"refused {what}: {text}", stamp=stamp)

    def flush(self, timeout_s: float) -> bool:
        """Wait, at most ``timeout_s``, until every subscriber has acknowledged what was
        reported (False: not within it). A reliable writer's sample that did not get
        through is repaired only after its next heartbeat: a node that sent its last
        status and exited at once could leave it undelivered."""
        from rclpy.duration import Duration

        return self.pub.wait_for_all_acked(Duration(nanoseconds=int(timeout_s * 1e9)))

    def report(self, level: bytes | int, message: str, stamp=None, log: bool = True, **values: Any) -> None:
        if log:  # one call site per severity: rclpy refuses to change it at a call site
            logger = self.node.get_logger()
            if level == self.OK:
                logger.info(message)
            elif level == self.WARN:
                logger.warning(message)
            else:
                logger.error(message)
        status = DiagnosticStatus(
            level=level if isinstance(level, bytes) else bytes([level]),
            name=f"ddarm/{self.name}",
            message=message,
            hardware_id="ddarm",
        )
        items = {**{k: v for k, v in self.counters.items()}, **values}
        status.values = [KeyValue(key=str(k), value=str(v)) for k, v in items.items()]
        msg = DiagnosticArray(status=[status])
        if stamp is not None:
            msg.header.stamp = stamp
        self.pub.publish(msg)


#: which rclpy executor a node spins in: the EventsExecutor (default) or the single-threaded
#: one (rclpy 7.1.6's EventsExecutor fails on raw subscriptions)
ExecutorKind = Literal["events", "single"]


#: set by SIGINT or SIGTERM in a process run by ``run_node``: its loops end cleanly
_SIGNALLED: list[int] = []

#: a graph process given this signal writes the Python stack of each of its threads to
#: stderr (its run log) and goes on: how ``ddarm launch`` shows where a stalled run's
#: processes are (blocked in a DDS write, waiting in a callback) before it stops them
STACK_DUMP_SIGNAL = signal.SIGUSR1


def dump_stacks_on_signal() -> None:
    """Install the stack dump of STACK_DUMP_SIGNAL (faulthandler: it runs in C, so a
    thread blocked in native code, holding the GIL or not, is shown too)."""
    import faulthandler
    import sys

    faulthandler.register(STACK_DUMP_SIGNAL, file=sys.stderr, all_threads=True)


def stop_signalled() -> bool:
    """Whether SIGINT or SIGTERM has asked this process (``run_node``) to stop."""
    return bool(_SIGNALLED)


def run_node(
    factory, args=None, executor_kind: ExecutorKind = "events", between: Callable[[], bool] | None = None
) -> int:
    """The Jazzy entry idiom (STYLE.md #15): init, spin in try, clean shutdown.

    ``factory`` returns one node or a list of nodes (composed in one process, one
    executor). SIGINT and SIGTERM both end the spin cleanly: Python's handlers, which run
    in this thread between callbacks, not rclpy's, which shut the context down from
    whichever thread the kernel picks (numpy's OpenBLAS and rclpy start threads at import,
    before any mask could cover them): a signal during the set-up then shut the context
    down under a half-built EventsExecutor, whose destructor aborted the process
    ("Destroying callback manager with callbacks remaining"; 1 start in 30 by hand).
    ``between`` runs between executor passes (the container's intra-process delivery);
    it returns whether it has more to do (then the executor does not wait). A node's
    ``stop_requested`` ends the loop once ``between`` has nothing left to deliver (the
    container's recorder gets the messages of the last tick).
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    previous = {sig: signal.signal(sig, lambda n, f: _SIGNALLED.append(n)) for sig in (signal.SIGINT, signal.SIGTERM)}
    dump_stacks_on_signal()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    nodes = []
    executor = None
    code = 0
    try:
        try:
            nodes = factory()
        except StartupError as exc:
            print(f"[{os.path.basename(sys.argv[0])}] cannot start: {exc}", file=sys.stderr, flush=True)
            raise SystemExit(2) from None
        nodes = list(nodes) if isinstance(nodes, (list, tuple)) else [nodes]
        if executor_kind == "events":
            from rclpy.experimental import EventsExecutor

            executor = EventsExecutor()
        else:
            executor = SingleThreadedExecutor()
        for node in nodes:
            executor.add_node(node)
        # EventsExecutor.spin() of rclpy 7.1.6 never runs timers here; spin_once does.
        while rclpy.ok() and not _SIGNALLED:
            try:
                busy = between() if between is not None else False
                if not busy and any(getattr(n, "stop_requested", False) for n in nodes):
                    break  # a node asked to stop, and nothing is left to deliver
                executor.spin_once(timeout_sec=0.0 if busy else (0.01 if between is not None else 0.1))
            except (KeyboardInterrupt, ExternalShutdownException, SystemExit):
                raise
            except FatalError as exc:
                nodes[0].get_logger().fatal(f"{exc}: {exc.__cause__!r}; exiting")
                code = 1
                break
            except Exception as exc:  # a failing callback must not take the node down
                if not rclpy.ok():
                    break
                import traceback

                nodes[0].get_logger().error(
                    f"callback failed, node keeps running: {exc!r}\n" + traceback.format_exc(limit=3)
                )
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit as exc:
        code = int(exc.code or 0)
    finally:
        if rclpy.ok() and (code or any(getattr(n, "exit_code", 0) for n in nodes)):
            for node in nodes:  # ending on an error: its last status reaches its subscribers
                status = getattr(node, "status", None)
                if isinstance(status, StatusReporter):
                    status.flush(FINAL_STATUS_TIMEOUT_S)
        # the executor lets go of every node before the nodes are destroyed: destroying a
        # node's entities under a live EventsExecutor can crash the process (rclpy#1644)
        if executor is not None:
            for node in nodes:
                executor.remove_node(node)
            executor.shutdown()
        for node in nodes:
            code = getattr(node, "exit_code", code) or code
            node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return code


def release_memory() -> None:
    """Give freed heap memory back to the OS (glibc malloc_trim) after a large message.

    A reference window (or its feedforward) is one message of 1.5 (0.5) MB at the default
    window (a user's trajectory is one message however long); without this, each process
    that took one keeps its peak size (measured when a whole one-hour reference was one
    message: the six servos held 4 GB). With ros2_ws/fastdds_profiles.xml (dynamic history memory,
    set by env.sh) DDS does not keep a copy either.
    """
    import ctypes
    import ctypes.util

    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name) if name else None
        if libc is not None and hasattr(libc, "malloc_trim"):
            libc.malloc_trim(0)
    except OSError:  # not glibc: nothing to do
        pass
