"""The live view: the graph's topics served to Foxglove over its WebSocket protocol
(``ros2 run ddarm_sim foxglove_view``; the foxglove-sdk server).

Every topic of the graph it discovers (hidden ones but an action's feedback and status
left out, as the recorder does) becomes a channel with the ROS 2 encoding (``cdr``
bytes as received, the ``ros2msg`` schema the bags carry), so Foxglove decodes a live
run exactly as it decodes its bag. A stamped topic (the per-tick ones, /tf, /clock) is
forwarded at most ``rate_hz`` by its stamps (simulated time), the others as they come.
A latched topic (/robot_description, /tf_static, the statuses) keeps its last message,
sent again to every client that subscribes to it later (the SDK keeps none). With each
/joint_states it forwards, the view adds the reference of that tick on a channel of its
own (graph/view.py's REFERENCE_CHANNEL; the graph sends references as windows), which
the shipped layout plots against the measured position.

It never holds the graph up: it is not in the lockstep (a reader like any, the plant does
not wait for it), and a slow or stalled browser loses frames in the SDK's queue, never
ticks. A message a client sends is not taken (the server offers no client publishing).
"""

from __future__ import annotations

import sys
import threading
from collections import deque

import numpy as np
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ddarm_control.graph.conversions import get_message, msg_to_sampled
from ddarm_control.graph.intra_process import GraphNode
from ddarm_control.graph.parameters import declare_parameters
from ddarm_control.graph.run import run_node
from ddarm_control.graph.status import StatusReporter
from ddarm_control.graph.topics import JOINT_STATES, JOINTS, REFERENCE, latched_reader_qos, publisher_qos, shown
from ddarm_control.messages.cdr import JointStateCdr
from ddarm_control.ticks import cdr_stamp_ns
from ddarm_control.trajectories.reference import Sampled
from ddarm_sim.graph import view
from ddarm_sim.graph.node_parameters import VIEW_PARAMETERS as PARAMETERS
from ddarm_sim.recording.schemas import message_definition

#: latched topics keep this many messages for a late subscriber (a status topic's last)
LATCHED_DEPTH = 1

#: states forwarded ahead of the latest reference window, kept for its reference: a window
#: overlaps the next by some ticks, so a few are enough (the view forwards at ``rate_hz``)
AWAITING_STATES = 64


class ViewNode(GraphNode):
    def __init__(self) -> None:
        import foxglove

        super().__init__("foxglove_view")
        self.p = declare_parameters(self, PARAMETERS)
        self.status = StatusReporter(self, "foxglove_view")
        self.period_ns = int(round(1e9 / self.p["rate_hz"]))
        self.channels: dict[str, foxglove.Channel] = {}
        self.next_ns: dict[str, int] = {}  # stamped topic -> the stamp it forwards next
        self.latched: dict[str, bytes] = {}  # latched topic -> its last message
        self.skipped: set[str] = set()
        self.sim_ns = 0  # the latest stamp forwarded
        #: the stamps of states forwarded beyond the latest window, whose reference goes out
        #: when their window comes (a fast graph's states can come before it)
        self.awaiting: deque[int] = deque(maxlen=AWAITING_STATES)
        self.lock = threading.Lock()  # the SDK calls on_subscribe from its own thread
        node = self

        class Listener(foxglove.ServerListener):
            def on_subscribe(self, client, channel) -> None:
                node.get_logger().info(f"{view.CLIENT_SUBSCRIBED} {channel.topic}")
                with node.lock:
                    last = node.latched.get(channel.topic)
                    target = node.channels.get(channel.topic)
                if last is not None and target is not None:
                    target.log(last, sink_id=client.id)

        self.server = foxglove.start_server(
            name="ddarm", host=self.p["host"], port=self.p["port"], server_listener=Listener()
        )
        self.reference: Sampled | None = None  # the latest reference window
        self.reference_cdr, self.no_effort = JointStateCdr(JOINTS), np.zeros(len(JOINTS))
        schema = foxglove.Schema(
            name="sensor_msgs/msg/JointState",
            encoding="ros2msg",
            data=message_definition("sensor_msgs/msg/JointState").encode(),
        )
        self.reference_channel = foxglove.Channel(view.REFERENCE_CHANNEL, schema=schema, message_encoding="cdr")
        window = get_message("ddarm_msgs/msg/SampledTrajectory")
        self.create_subscription(window, REFERENCE, self.on_reference, latched_reader_qos())
        self.discover()
        self.create_timer(self.p["discovery_period_s"], self.discover)
        ws = view.ws_url(self.p["host"], self.server.port)
        self.status.report(
            StatusReporter.OK,
            f"foxglove view ready: {ws} (Foxglove: open a connection, Foxglove WebSocket; or "
            f"{self.server.app_url()}; layout: {view.layout_file()})",
        )

    def on_reference(self, msg) -> None:
        try:
            self.reference = msg_to_sampled(msg, list(JOINTS))
        except ValueError as exc:
            self.status.refuse("reference", str(exc))
            return
        waiting = list(self.awaiting)
        self.awaiting.clear()
        for stamp in waiting:
            self._reference_at(stamp)

    def discover(self) -> None:
        import foxglove

        for name, types in self.get_topic_names_and_types():
            if name in self.channels or name in self.skipped or not types or not shown(name):
                continue
            # latched or not: as the graph publishes its own topics, else as the publishers
            # do (a topic with subscribers only, so far, is looked at again next time)
            graph, infos = publisher_qos(name), self.get_publishers_info_by_topic(name)
            if graph is None and not infos:
                continue
            durabilities = [graph.durability] if graph is not None else [i.qos_profile.durability for i in infos]
            latched = all(d == DurabilityPolicy.TRANSIENT_LOCAL for d in durabilities)
            try:
                msg_type = get_message(types[0])
                schema = foxglove.Schema(name=types[0], encoding="ros2msg", data=message_definition(types[0]).encode())
            except Exception as exc:  # a type this machine cannot load: left out, said once
                self.skipped.add(name)
                self.status.report(StatusReporter.WARN, f"not serving {name} ({types[0]}): {exc}")
                continue
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_LAST,
                depth=LATCHED_DEPTH if latched else 10,
                reliability=ReliabilityPolicy.RELIABLE if latched else ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
            )
            with self.lock:
                self.channels[name] = foxglove.Channel(name, schema=schema, message_encoding="cdr")
            self.create_subscription(
                msg_type, name, lambda data, n=name, kept=latched: self.forward(n, data, kept), qos, raw=True
            )

    def forward(self, name: str, data: bytes, latched: bool) -> None:
        """One message to the browser, unless a stamped topic had one within the period."""
        stamp = cdr_stamp_ns(data)
        if stamp is not None and not latched:
            if stamp < self.next_ns.get(name, -1):
                return
            self.next_ns[name] = stamp - stamp % self.period_ns + self.period_ns
            self.sim_ns = max(self.sim_ns, stamp)
        with self.lock:
            if latched:
                self.latched[name] = data
            channel = self.channels[name]
        # log time: simulated, as in a bag (an unstamped message at the latest stamp seen)
        channel.log(data, log_time=stamp if stamp is not None and not latched else self.sim_ns)
        if name == JOINT_STATES and stamp is not None:
            self._reference_at(stamp)

    def _reference_at(self, stamp: int) -> None:
        """The reference of the tick stamped ``stamp``, if the latest window has it."""
        ref = self.reference
        if ref is None:
            return
        period_ns = int(round(ref.period_s * 1e9))
        if period_ns <= 0 or stamp % period_ns:
            return
        row = ref.row(stamp // period_ns)
        if row is None:
            self.awaiting.append(stamp)
            return
        sec, nanosec = divmod(stamp, 1_000_000_000)
        data = self.reference_cdr.encode(sec, nanosec, ref.position[row], ref.velocity[row], self.no_effort)
        self.reference_channel.log(data, log_time=stamp)

    def destroy_node(self) -> None:
        self.server.stop()
        super().destroy_node()


def main(args=None) -> int:
    return run_node(ViewNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
