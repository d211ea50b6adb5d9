"""Intra-process delivery between the nodes of one process (the container layout).

rclcpp's component containers hand a message from one node to another node of the same
process without DDS (intra-process communication); rclpy has none. This module does it
for DDArm's nodes, which all derive from ``GraphNode``: in a process that has installed
an ``IntraProcess`` (``install``), their publishers and subscriptions go through it.

The rules:
- A topic with a publisher in the process is delivered in the process: each of its
  subscribers there gets what was published (no copy, no wake-up), converted at most once
  when it asked for the other form: a raw subscriber (the recorder) gets bytes, an
  ordinary one an object, a per-tick reader (``GraphNode.create_tick_subscription``) the
  message as published. The plant and the servos publish their per-tick messages as CDR
  bytes (messages/cdr.py), so the bag gets them without serialization. Delivery is in publish
  order, from the process's loop (``drain``), never inside ``publish``, so a chain of
  callbacks (state -> servo -> command -> plant -> next state) is a loop, not a recursion.
- Such a message goes through DDS as well only when a subscriber outside the process is
  matched (a user's node, ``ros2 topic echo``, a viewer), and always on a transient-local
  topic (a late joiner outside gets its latched copy from DDS).
- A topic with no publisher in the process (a user's trajectory, an external controller's
  commands, a disturbance) is subscribed through DDS as usual; raw subscribers of it there
  of one type and QoS (the realtime plant, the recorder) share one take. A publisher outside the
  process on a topic that has one inside is not heard inside (DDArm's graph has no such
  topic: each topic has one publishing node).
- A transient-local publisher keeps its last ``depth`` messages for subscribers that come
  later, as DDS's durability does.
Which subscriptions are local is decided once every node of the process exists
(``connect``); a subscription created later is decided when it is created.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.serialization import deserialize_message, serialize_message

from .run import FatalError, PolledSubscription, poll_each, run_later

#: how often a publisher asks DDS whether a subscriber outside the process is matched: a
#: subscriber that comes during a run gets its messages from at most this much later
OUTSIDE_COUNT_PERIOD_S = 0.1

#: the process's intra-process delivery, when the process has one (``install``)
_INSTALLED: IntraProcess | None = None


def install(bus: IntraProcess | None) -> None:
    """Route every GraphNode created from now on through ``bus`` (None: plain DDS)."""
    global _INSTALLED
    _INSTALLED = bus


class LocalSubscription:
    """A subscription served by the process's IntraProcess, or through DDS (``dds``)."""

    def __init__(
        self,
        node: Node,
        msg_type: Any,
        topic: str,
        callback: Callable,
        qos: QoSProfile,
        raw: bool,
        kwargs: dict,
        as_published: bool = False,
        pending: list | None = None,
    ) -> None:
        """``as_published``: the callback takes the object or its bytes, whichever was
        published (``raw`` is then False: from DDS it gets objects, the executor's way);
        ``pending``: from DDS, a PolledSubscription in that list (``take_pending``)."""
        self.node, self.msg_type, self.topic_name = node, msg_type, topic
        self.callback, self.qos, self.raw, self.kwargs = callback, qos, raw, kwargs
        self.as_published, self.pending = as_published, pending
        self.dds: Any = None  # the rclpy Subscription (or a PolledSubscription), when served by DDS
        self.local = False

    def deliver(self, msg: Any, converted: list) -> None:
        """``msg`` as published (an object or CDR bytes); ``converted``: its other form,
        made by the first subscriber that needs it, for the rest."""
        data = msg
        if not self.as_published and self.raw != isinstance(msg, bytes):
            if not converted:
                converted.append(serialize_message(msg) if self.raw else deserialize_message(msg, self.msg_type))
            data = converted[0]
        if self.raw:
            now = time.time_ns()
            self.callback(data, {"source_timestamp": now, "received_timestamp": now})
        else:
            self.callback(data)


class LocalPublisher:
    """A publisher whose messages reach the process's subscribers directly."""

    def __init__(self, bus: IntraProcess, dds, topic: str, qos: QoSProfile) -> None:
        self.bus, self.dds, self.topic_name = bus, dds, topic
        self.latched = qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
        self.history: deque | None = deque(maxlen=max(1, qos.depth)) if self.latched else None
        self._outside = (0, -1.0)  # (subscribers outside the process, when counted)

    def publish(self, msg: Any) -> None:
        subscribers = self.bus.local.get(self.topic_name)
        if subscribers:
            self.bus.queue.append((subscribers, msg))
        if self.history is not None:
            self.history.append(msg)
        if self.latched or self._subscribers_outside() > 0:
            self.dds.publish(msg)

    def _subscribers_outside(self) -> int:
        """DDS's count, asked at most every OUTSIDE_COUNT_PERIOD_S (matching is
        asynchronous anyway; asking on every publish cost ~3 us a message)."""
        count, at = self._outside
        now = time.monotonic()
        if now - at > OUTSIDE_COUNT_PERIOD_S:
            count = self.dds.get_subscription_count()
            self._outside = (count, now)
        return count

    def get_subscription_count(self) -> int:
        """Subscribers in the process and outside it."""
        return len(self.bus.local.get(self.topic_name, ())) + self.dds.get_subscription_count()

    def __getattr__(self, name: str) -> Any:  # handle, destroy, wait_for_all_acked, ...
        return getattr(self.dds, name)


#: how often the delivery passes (one after each executor event) take the polled
#: subscriptions, the recorder's copies of topics from outside: at every pass they were a
#: large share of the realtime container's CPU (tests/bench/README.md); they can wait a tick
POLL_PERIOD_S = 0.001


class IntraProcess:
    """``running``: whether the process still runs (delivery stops once SIGINT or SIGTERM
    has asked it to)."""

    def __init__(self, running: Callable[[], bool] = lambda: True) -> None:
        self.running = running
        self.publishers: dict[str, list[LocalPublisher]] = {}
        #: a topic's subscribers in the process, a new tuple at each change: a queued message
        #: keeps the ones of its publish without a copy
        self.local: dict[str, tuple[LocalSubscription, ...]] = {}
        self.undecided: list[LocalSubscription] = []
        self.connected = False
        self.queue: deque = deque()
        #: the raw subscriptions served by DDS (a topic published outside the process, e.g.
        #: an external controller's commands to the recorder), taken by the delivery passes
        #: every POLL_PERIOD_S: no executor takes them (the EventsExecutor of rclpy 7.1.6
        #: cannot take raw ones)
        self.polled: list[PolledSubscription] = []
        #: such a topic's one DDS subscription: another subscriber in the process of the same
        #: type and QoS (the recorder's copy of the realtime plant's commands) shares its take
        #: (then at the plant's period): no message is taken twice
        self.outside: dict[str, PolledSubscription] = {}
        #: the other subscribers' calls of a take at a node's period, made by the next
        #: delivery pass (after the plant has stepped and published)
        self.later: list = []
        self._poll_due = 0.0

    # -- building ----------------------------------------------------------------------
    def publisher(self, node: Node, msg_type: Any, topic: str, qos: QoSProfile | int, **kwargs) -> LocalPublisher:
        qos = _profile(qos)
        dds = Node.create_publisher(node, msg_type, topic, qos, **kwargs)
        pub = LocalPublisher(self, dds, dds.topic_name, qos)
        self.publishers.setdefault(pub.topic_name, []).append(pub)
        return pub

    def subscription(
        self,
        node: Node,
        msg_type: Any,
        topic: str,
        callback: Callable,
        qos: QoSProfile | int,
        raw: bool = False,
        as_published: bool = False,
        pending: list | None = None,
        **kwargs,
    ) -> LocalSubscription:
        name = node.resolve_topic_name(topic)
        sub = LocalSubscription(node, msg_type, name, callback, _profile(qos), raw, kwargs, as_published, pending)
        if self.connected:
            self._decide(sub)
        else:
            self.undecided.append(sub)
        return sub

    def connect(self) -> None:
        """Every node of the process exists: serve each subscription in the process or by DDS."""
        self.connected = True
        for sub in self.undecided:
            self._decide(sub)
        self.undecided = []

    def _decide(self, sub: LocalSubscription) -> None:
        pubs = self.publishers.get(sub.topic_name)
        if not pubs and (sub.raw or sub.pending is not None) and isinstance(sub.node, GraphNode):
            shared, asks = self.outside.get(sub.topic_name), sub.pending is not None
            if (
                shared is not None
                and shared.shares(sub.msg_type, sub.qos)
                and (shared in self.polled or not asks)  # not another node's period's
            ):  # one take for both
                if sub.pending is not None:  # now taken at the node's period, its call first
                    self.polled.remove(shared)
                    sub.pending.append(shared)
                    shared.callbacks.insert(0, sub.callback)  # the others' calls wait (take_pending)
                else:
                    shared.callbacks.append(sub.callback)
            else:
                shared = PolledSubscription(
                    sub.node.hidden_node(), sub.msg_type, sub.topic_name, sub.callback, sub.qos, raw=True
                )
                (self.polled if sub.pending is None else sub.pending).append(shared)  # by drain / by its node
                self.outside.setdefault(sub.topic_name, shared)
            sub.dds = shared
            return
        if not pubs:
            sub.dds = Node.create_subscription(
                sub.node, sub.msg_type, sub.topic_name, sub.callback, sub.qos, raw=sub.raw, **sub.kwargs
            )
            return
        sub.local = True
        self.local[sub.topic_name] = (*self.local.get(sub.topic_name, ()), sub)
        for pub in pubs:  # what a transient-local publisher has kept
            if pub.history and sub.qos.durability == DurabilityPolicy.TRANSIENT_LOCAL:
                self.queue.extend(((sub,), msg) for msg in pub.history)

    def remove(self, sub: LocalSubscription) -> None:
        if sub.local:
            self.local[sub.topic_name] = tuple(s for s in self.local[sub.topic_name] if s is not sub)
            sub.local = False
        elif isinstance(sub.dds, PolledSubscription):
            polled, sub.dds = sub.dds, None
            polled.callbacks.remove(sub.callback)
            if sub.pending is not None and polled in sub.pending:  # its node's period takes it no more
                sub.pending.remove(polled)
                if polled.callbacks:
                    self.polled.append(polled)  # the others': the delivery passes again
            if not polled.callbacks:
                if polled in self.polled:
                    self.polled.remove(polled)
                if self.outside.get(sub.topic_name) is polled:
                    del self.outside[sub.topic_name]
                polled.destroy()
        elif sub.dds is not None:
            sub.node.destroy_subscription(sub.dds)
            sub.dds = None

    # -- running -----------------------------------------------------------------------
    def drain(self, budget_s: float, poll: bool = False) -> bool:
        """Deliver queued messages (and what their callbacks publish) for up to
        ``budget_s`` of wall time; whether some are still queued. The polled
        subscriptions are taken first when POLL_PERIOD_S has passed since they last were,
        or ``poll`` asks (the last pass before the process ends). A callback that raises
        is logged by its node and the others still get the message; a FatalError ends
        the process's loop."""
        now = time.perf_counter()
        if poll or now >= self._poll_due:
            self._poll_due = now + POLL_PERIOD_S
            poll_each(self.polled)
        run_later(self.later)
        queue = self.queue
        end = time.perf_counter() + budget_s
        n = 0
        while queue:
            n += 1
            if n % 32 == 0 and not self.running():  # asking costs ~2 us: now and then
                break
            subscribers, msg = queue.popleft()
            converted: list = []
            for sub in subscribers:
                if not sub.local:
                    continue  # removed since
                try:
                    sub.deliver(msg, converted)
                except FatalError:
                    raise
                except Exception as exc:  # as the executor's loop does
                    sub.node.get_logger().error(f"callback on {sub.topic_name} failed, node keeps running: {exc!r}")
            if time.perf_counter() > end:
                break
        return bool(queue)


def _profile(qos: QoSProfile | int) -> QoSProfile:
    """rclpy takes a depth for a profile too (keep last, reliable, volatile)."""
    return QoSProfile(depth=qos) if isinstance(qos, int) else qos


class GraphNode(Node):
    """A DDArm node: plain rclpy, or delivered in the process when an IntraProcess is
    installed (the container layout)."""

    intra_process: IntraProcess | None = None  # rclpy's own publishers (parameter events): DDS

    def __init__(self, node_name: str, **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        self.intra_process = _INSTALLED
        self._poll_node: Node | None = None
        self._poll_timers: dict[float, list[PolledSubscription]] = {}
        self._pending: list[PolledSubscription] = []  # taken by take_pending

    def create_polled_subscription(self, msg_type, topic, callback, qos_profile, period_s: float, raw: bool = False):
        """A topic this node takes every ``period_s`` of wall time (PolledSubscription;
        those of one period in one timer, in the order created); in a container, where a
        message costs no wake-up, an ordinary subscription."""
        if self.intra_process is not None:
            return self.create_subscription(msg_type, topic, callback, qos_profile, raw=raw)
        polled = PolledSubscription(
            self.hidden_node(), msg_type, self.resolve_topic_name(topic), callback, _profile(qos_profile), raw
        )
        group = self._poll_timers.get(period_s)
        if group is None:
            group = self._poll_timers[period_s] = []
            self.create_timer(period_s, lambda: poll_each(group))
        group.append(polled)
        return polled

    def destroy_polled_subscription(self, subscription) -> None:
        """Undo ``create_polled_subscription`` (its period's timer stays, polling the rest)."""
        if not isinstance(subscription, PolledSubscription):
            self.destroy_subscription(subscription)
            return
        subscription.destroy()
        for group in self._poll_timers.values():
            if subscription in group:
                group.remove(subscription)

    def hidden_node(self) -> Node:
        """The node's hidden twin (``_<node>_poll``) that holds its polled subscriptions."""
        if self._poll_node is None:
            # global arguments off: a `-r __node:=...` of the process must not rename it too
            self._poll_node = Node(
                f"_{self.get_name()}_poll",
                namespace=self.get_namespace(),
                context=self.context,
                use_global_arguments=False,
                enable_rosout=False,
                start_parameter_services=False,
            )
        return self._poll_node

    def destroy_node(self) -> None:
        if self._poll_node is not None:
            self._poll_node.destroy_node()
            self._poll_node = None
        super().destroy_node()

    def create_publisher(self, msg_type, topic, qos_profile, **kwargs):
        if self.intra_process is None:
            return super().create_publisher(msg_type, topic, qos_profile, **kwargs)
        return self.intra_process.publisher(self, msg_type, topic, qos_profile, **kwargs)

    def create_subscription(self, msg_type, topic, callback, qos_profile, **kwargs):
        if self.intra_process is None:
            return super().create_subscription(msg_type, topic, callback, qos_profile, **kwargs)
        return self.intra_process.subscription(self, msg_type, topic, callback, qos_profile, **kwargs)

    def create_tick_subscription(self, msg_type, topic, take, qos_profile, when_asked: bool = False):
        """A per-tick topic (/joint_states, a command) for ``take``, which reads a message
        given as CDR bytes or as the object: through DDS the bytes (raw), in a container
        the message as its publisher in the process published it (the plant's and the
        servos' bytes), or objects from DDS for a topic published outside the process.
        ``when_asked``: what DDS brings is taken raw only at ``take_pending`` (the realtime
        plant's period: a command matters only when it steps), ``take(data, info)``: no
        wake-up, no object built; a publisher in the process still hands over as it comes."""
        if when_asked and self.intra_process is None:
            polled = PolledSubscription(
                self.hidden_node(), msg_type, self.resolve_topic_name(topic), take, _profile(qos_profile), raw=True
            )
            self._pending.append(polled)
            return polled
        if self.intra_process is None:
            return super().create_subscription(msg_type, topic, take, qos_profile, raw=True)
        return self.intra_process.subscription(
            self, msg_type, topic, take, qos_profile, as_published=True, pending=self._pending if when_asked else None
        )

    def take_pending(self) -> None:
        """Take what DDS holds for the ``when_asked`` subscriptions, in order."""
        poll_each(self._pending, None if self.intra_process is None else self.intra_process.later)

    def destroy_subscription(self, subscription) -> bool:
        if isinstance(subscription, LocalSubscription) and self.intra_process is not None:
            self.intra_process.remove(subscription)
            return True
        return super().destroy_subscription(subscription)
