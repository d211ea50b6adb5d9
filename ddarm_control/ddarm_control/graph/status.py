"""A node's status: diagnostic_msgs/DiagnosticArray on /ddarm/<node>/status, logged
once, refusals counted (``StatusReporter``)."""

from __future__ import annotations

from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.qos import QoSProfile

from ..graph.announce import EVENT, STATE, event_values
from ..graph.topics import status_qos, status_topic

# -- status ---------------------------------------------------------------------------
#: how many refusals of one kind a node reports before it reports only every 1000th
MAX_REPORTED = 10


#: how long a node that ends by itself (its run done, or an error; ``run_node``) waits for
#: its statuses to be acknowledged before it exits: a status sent just before the exit was
#: lost on a loaded machine (the plant's "cannot start"; its "finished" in a CI run), and a
#: lost one is repaired only at the writer's next heartbeat (1.98-1.99 s measured); 3 s
#: leaves a margin. A node stopped by a signal does not wait: the recorder, stopped last,
#: would wait for the readers of the nodes stopped before it (about 2 s a run, measured);
#: the launcher reads its closing words from its log when the status does not come.
FINAL_STATUS_TIMEOUT_S = 3.0


class StatusReporter:
    """Publishes diagnostic_msgs/DiagnosticArray on /ddarm/<node>/status and logs once."""

    OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR

    def __init__(self, node: Node, name: str, qos: QoSProfile | None = None) -> None:
        self.node = node
        self.name = name
        self.pub = node.create_publisher(DiagnosticArray, status_topic(name), qos or status_qos())
        self.counters: dict[str, int] = {}
        self.state: dict[str, str] = {}  # the event every later status carries (``announce_state``)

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

    def announce(self, message: str, level: bytes | int = DiagnosticStatus.OK, /, **values: Any) -> None:
        """Report an event of the run (graph/announce.py): ``message`` begins with its words,
        and the status's values carry it and ``values``, typed for the launcher."""
        self._report(level, message, None, True, event_values(message, **values))

    def announce_state(self, message: str, /, **values: Any) -> None:
        """``announce`` an event that is the node's state from now on: every later status
        carries it too (``announce.STATE``)."""
        said = event_values(message, **values)
        self.state = {STATE: said[EVENT]}
        self._report(self.OK, message, None, True, said)

    def report(self, level: bytes | int, message: str, stamp=None, log: bool = True, **values: Any) -> None:
        self._report(level, message, stamp, log, values)

    def _report(self, level: bytes | int, message: str, stamp, log: bool, values: dict[str, Any]) -> None:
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
        items = {**self.state, **self.counters, **values}
        status.values = [KeyValue(key=str(k), value=str(v)) for k, v in items.items()]
        msg = DiagnosticArray(status=[status])
        if stamp is not None:
            msg.header.stamp = stamp
        self.pub.publish(msg)
