"""How a node process runs: ``run_node`` (init, spin, clean shutdown on SIGINT and
SIGTERM, one line and exit 2 for a node that cannot start), the subscriptions it takes
when it asks rather than when the executor does (``PolledSubscription``), the stack dump
of a stalled process, and giving freed memory back."""

from __future__ import annotations

import faulthandler
import functools
import os
import signal
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Literal

from ..graph.announce import STACK_DUMP_SIGNAL
from ..graph.parameters import StartupError
from ..graph.status import FINAL_STATUS_TIMEOUT_S, StatusReporter

if TYPE_CHECKING:
    from rclpy.node import Node
    from rclpy.qos import QoSProfile


class FatalError(Exception):
    """Raised by a callback when the node cannot go on (e.g. the plant's physics failed):
    ``run_node`` ends the process with exit status 1 instead of logging and spinning on."""


#: which rclpy executor a node spins in: the EventsExecutor (default) or the single-threaded
#: one (rclpy 7.1.6's EventsExecutor fails on raw subscriptions)
ExecutorKind = Literal["events", "single"]


#: how long destroying a process's nodes (the recorder's bag closed, the DDS participant
#: let go) and shutting rclpy down may take before the process ends itself with exit status
#: 1 and its threads' stacks on stderr (faulthandler's watchdog thread, which runs in C):
#: it takes well under a second. Fast DDS 2.14 can deadlock in it (the participant's
#: destruction waits for a discovery callback that waits for a lock the destruction holds;
#: seen once in a test's teardown), and a process stuck in native code that holds the GIL
#: runs no Python signal handler: neither SIGINT nor SIGTERM (the one it gets when its
#: launcher dies) would end it, and it would spin on after its launcher has gone
TEARDOWN_TIMEOUT_S = 10.0

#: set by SIGINT or SIGTERM in a process run by ``run_node``: its loops end cleanly
_SIGNALLED: list[int] = []


def dump_stacks_on_signal() -> None:
    """Install the stack dump of STACK_DUMP_SIGNAL (faulthandler: it runs in C, so a
    thread blocked in native code, holding the GIL or not, is shown too)."""
    faulthandler.register(STACK_DUMP_SIGNAL, file=sys.stderr, all_threads=True)


def stop_signalled() -> bool:
    """Whether SIGINT or SIGTERM has asked this process (``run_node``) to stop."""
    return bool(_SIGNALLED)


def run_node(
    factory, args=None, executor_kind: ExecutorKind = "events", between: Callable[[bool], bool] | None = None
) -> int:
    """The Jazzy entry idiom (STYLE.md #15): init, spin in try, clean shutdown.

    ``factory`` returns one node or a list of nodes (composed in one process, one
    executor). SIGINT and SIGTERM both end the spin cleanly: Python's handlers, which run
    in this thread between callbacks, not rclpy's, which shut the context down from
    whichever thread the kernel picks (numpy's OpenBLAS and rclpy start threads at import,
    before any mask could cover them): a signal during the set-up then shut the context
    down under a half-built EventsExecutor, whose destructor aborted the process
    ("Destroying callback manager with callbacks remaining"; 1 start in 30 by hand).
    ``between(ending)`` runs between executor passes (the container's intra-process
    delivery); it returns whether it has more to do (then the executor does not wait).
    A node's ``stop_requested`` ends the loop once ``between`` has nothing left to deliver
    (the container's recorder gets the messages of the last tick); ``ending`` says so to
    each of those last passes.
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
                ending = any(getattr(n, "stop_requested", False) for n in nodes)
                busy = between(ending) if between is not None else False
                if ending and not busy:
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
        ended = any(getattr(n, "exit_code", 0) or getattr(n, "stop_requested", False) for n in nodes)
        if rclpy.ok() and (code or ended):
            for node in nodes:  # ending by itself (done, or an error): its last status reaches its subscribers
                status = getattr(node, "status", None)
                if isinstance(status, StatusReporter):
                    status.flush(FINAL_STATUS_TIMEOUT_S)
        # the executor lets go of every node before the nodes are destroyed: destroying a
        # node's entities under a live EventsExecutor can crash the process (rclpy#1644)
        faulthandler.dump_traceback_later(TEARDOWN_TIMEOUT_S, exit=True, file=sys.stderr)
        try:
            if executor is not None:
                for node in nodes:
                    executor.remove_node(node)
                executor.shutdown()
            for node in nodes:
                code = getattr(node, "exit_code", code) or code
                node.destroy_node()
            rclpy.try_shutdown()
        finally:
            faulthandler.cancel_dump_traceback_later()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return code


class PolledSubscription:
    """A subscription taken when asked (a timer, a delivery pass, the realtime plant's
    period) rather than by the executor: a high-rate topic a node needs now and then (the
    trajectory node's /clock), a raw one the EventsExecutor of rclpy 7.1.6 cannot take,
    commands needed only at a step. On a hidden node (``_<node>_poll``, same context)
    that no executor spins: no message wakes the process. ``poll`` takes every message
    DDS holds, in order, calling each of ``callbacks`` with ``(message, info)`` as the
    executor would; given ``later``, the first one only, the others' calls appended to
    ``later`` (a node's take at its period, the recorder's copy after its step:
    ``run_later``)."""

    def __init__(
        self, hidden: Node, msg_type: Any, topic: str, callback: Callable, qos: QoSProfile, raw: bool = False
    ) -> None:
        self.subscription = hidden.create_subscription(msg_type, topic, lambda *_: None, qos, raw=raw)
        self.hidden, self.msg_type, self.raw, self.qos = hidden, msg_type, raw, qos
        self.callbacks = [callback]

    def shares(self, msg_type: Any, qos: QoSProfile) -> bool:
        """Whether a subscriber of ``msg_type`` and ``qos`` gets from this one what its own
        subscription would: raw bytes of the same type, the same history, reliability and
        durability, a queue at least as deep."""
        q = self.qos
        same = (qos.history, qos.reliability, qos.durability) == (q.history, q.reliability, q.durability)
        return self.raw and msg_type is self.msg_type and same and qos.depth <= q.depth

    def destroy(self) -> None:
        self.hidden.destroy_subscription(self.subscription)

    def poll(self, later: list | None = None) -> None:
        first, *rest = self.callbacks
        while True:
            with self.subscription.handle:
                taken = self.subscription.handle.take_message(self.msg_type, self.raw)
            if taken is None:
                return
            self.call(first, taken)
            for callback in rest:
                if later is None:
                    self.call(callback, taken)
                else:
                    later.append((self, callback, taken))

    def call(self, callback: Callable, taken: tuple) -> None:
        """``callback(*taken)``; an exception is logged, as the executor's loop does (the
        other callbacks still get the message); a FatalError ends the process's loop."""
        try:
            callback(*taken)
        except FatalError:
            raise
        except Exception as exc:
            self.hidden.get_logger().error(f"callback on {self.subscription.topic_name} failed: {exc!r}")


def poll_each(group: list[PolledSubscription], later: list | None = None) -> None:
    """Take each of ``group``, in order (``later``: as ``PolledSubscription.poll``)."""
    for sub in group:
        sub.poll(later)


def run_later(later: list) -> None:
    """The calls ``poll`` put off, in order; ``later`` is emptied."""
    if not later:  # every delivery pass asks: mostly nothing waits
        return
    calls = later[:]
    later.clear()
    for sub, callback, taken in calls:
        sub.call(callback, taken)


def release_memory() -> None:
    """Give freed heap memory back to the OS (glibc malloc_trim) after a large message.

    A reference window (or its feedforward) is one message of 1.5 (0.5) MB at the default
    window (a user's trajectory is one message however long); without this, each process
    that took one keeps its peak size (measured when a whole one-hour reference was one
    message: the six servos held 4 GB). With ros2_ws/fastdds_profiles.xml (dynamic history memory,
    set by env.sh) DDS does not keep a copy either.
    """
    trim = _malloc_trim()
    if trim is not None:
        trim(0)


@functools.cache
def _malloc_trim():
    """glibc's malloc_trim, looked up once (``find_library`` runs ldconfig, about 1 ms
    of a forked process, at every call); None where there is none (not glibc)."""
    import ctypes
    import ctypes.util

    name = ctypes.util.find_library("c")
    try:
        return getattr(ctypes.CDLL(name), "malloc_trim", None) if name else None
    except OSError:
        return None
