"""The launcher's own node on the run's domain: the recorder's and the plant's latched
statuses, handed to ``announce.RunEvents`` as they arrive (a thread spins it)."""
from __future__ import annotations

import threading
from typing import Mapping

from ddarm_sim.runs.announce import RunEvents
from ddarm_sim.runs.processes import graph_participant

#: the node's name on the run's domain (``ros2 node list`` shows it beside the graph's)
NODE_NAME = "ddarm_launch"


class StatusWatch:
    def __init__(self, events: RunEvents, domain_id: int, env: Mapping[str, str]) -> None:
        """``env``: the run's (processes.graph_env), whose discovery and transport it takes.
        Subscribes before any node of the run starts; transient local, so a status sent
        before the subscription matched still arrives."""
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from ddarm_control.nodes.common import status_qos, status_topic
        self.context = rclpy.Context()
        with graph_participant(env):
            rclpy.init(args=[NODE_NAME], context=self.context, domain_id=domain_id)
            self.node = rclpy.create_node(NODE_NAME, context=self.context, enable_rosout=False,
                                          start_parameter_services=False)
        for source in ("recorder", "plant"):
            self.node.create_subscription(
                DiagnosticArray, status_topic(source),
                lambda msg, source=source: [events.hear(source, st.message) for st in msg.status], status_qos())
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
