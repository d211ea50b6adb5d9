"""The launcher's own node on the run's domain: the recorder's and the plant's latched
statuses, handed to ``announce.RunEvents`` as they arrive (a thread spins it); and how
a node in this process joins a graph (``graph_node``: the test probe's too)."""

from __future__ import annotations

import threading
from collections.abc import Mapping
from typing import Any

from ddarm_control.graph.announce import RunEvents
from ddarm_sim.runs.processes import participant_env

#: the node's name on the run's domain (``ros2 node list`` shows it beside the graph's)
NODE_NAME = "ddarm_launch"


def graph_node(name: str, domain_id: int, env: Mapping[str, str], **node_options: Any):
    """An rclpy node in a context of its own on ``domain_id`` that talks to the graph as the
    graph's processes do: made while this process's environment has ``env``'s (graph_env's)
    discovery range and Fast DDS profile (a localhost graph: UDP on the loopback, no shared
    memory). Fast DDS reads the profile file once a process, at its first participant: the
    launcher's node and the test probe are made this way. ``node.context`` is its context."""
    import rclpy

    context = rclpy.Context()
    with participant_env(env):
        rclpy.init(args=[name], context=context, domain_id=domain_id)
        return rclpy.create_node(name, context=context, **node_options)


class StatusWatch:
    def __init__(self, events: RunEvents, domain_id: int, env: Mapping[str, str]) -> None:
        """``env``: the run's (processes.graph_env), whose discovery and transport it takes.
        Subscribes before any node of the run starts; transient local, so a status sent
        before the subscription matched still arrives."""
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor

        from ddarm_control.graph.topics import status_qos, status_topic

        self.node = graph_node(NODE_NAME, domain_id, env, enable_rosout=False, start_parameter_services=False)
        self.context = self.node.context

        def heard(source: str):
            def take(msg) -> None:
                for st in msg.status:
                    events.hear(source, st.message, {kv.key: kv.value for kv in st.values})

            return take

        for source in RunEvents.SOURCES:
            self.node.create_subscription(DiagnosticArray, status_topic(source), heard(source), status_qos())
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._spin, name="ddarm-status-watch", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stopping.is_set():
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        import rclpy

        self._stopping.set()
        self._thread.join()
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
