"""The robot state publisher: the arm for RViz2, Foxglove and bags (a thin adapter).

Publishes:
  /robot_description   std_msgs/String          the URDF, once (transient local)
  /tf_static           tf2_msgs/TFMessage       the URDF's fixed joints, once (transient local)
  /tf                  tf2_msgs/TFMessage       each revolute joint's parent -> child link
                                                transform, every ``period_ticks``-th tick
  /ddarm/state_publisher/status                 refused states
Subscribes /joint_states (best effort: it is off the lockstep's critical path; the plant
never waits for it; over DDS as bytes, decoding only the states it publishes /tf for) and, in a recorded run, the recorder's latched status (a re-sent
state's /tf goes out again until the recorder says it is recording). Frames are the
URDF's link names; each /tf carries the state's stamp. The transforms are
ddarm_description.kinematics.urdf_tree's (the URDF read directly). A state with a
non-finite value, a missing joint or arrays of the wrong length gives no /tf and a status
naming the problem; the node keeps running.
"""

from __future__ import annotations

import math
import sys

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TransformStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from ddarm_control.graph import announce
from ddarm_control.graph.intra_process import GraphNode
from ddarm_control.graph.parameters import declare_parameters
from ddarm_control.graph.run import run_node
from ddarm_control.graph.status import StatusReporter
from ddarm_control.graph.topics import (
    JOINT_STATES,
    ROBOT_DESCRIPTION,
    STATE_BACKLOG,
    TF,
    TF_STATIC,
    latched_qos,
    status_topic,
    tf_qos,
    tick_qos,
)
from ddarm_control.messages.cdr import CdrError, TfMessageCdr, read_joint_state
from ddarm_control.ticks import TickClock, cdr_stamp_ns
from ddarm_description.kinematics.urdf_tree import UrdfJoint, UrdfTree
from ddarm_sim.graph.node_parameters import STATE_PUBLISHER_PARAMETERS as PARAMETERS


def transform_msg(joint: UrdfJoint, q: float, stamp) -> TransformStamped:
    msg = TransformStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = joint.parent
    msg.child_frame_id = joint.child
    v, r = msg.transform.translation, msg.transform.rotation
    v.x, v.y, v.z, r.x, r.y, r.z, r.w = joint.pose(q)
    return msg


#: over DDS the node takes its states as bytes every this much wall time and decodes only
#: the states of the ticks it publishes /tf for (the stamp is read from the bytes:
#: ticks.cdr_stamp_ns): a /joint_states decoded a tick cost the node most of its CPU
#: (tests/bench/README.md). ASSUMPTION: 2 ms, a /tf at most that late for a viewer, a few
#: states taken per wake-up at 1 kHz; in a container the plant's bytes come as published.
STATE_POLL_PERIOD_S = 0.002


class StatePublisherNode(GraphNode):
    def __init__(self) -> None:
        super().__init__("state_publisher")
        p = declare_parameters(self, PARAMETERS)
        self.tree = UrdfTree.from_file(p["urdf"] or None)
        self.clock = TickClock.from_rate(p["control_rate_hz"])
        self.period_ticks = p["period_ticks"]
        self.status = StatusReporter(self, "state_publisher")
        self.pub_description = self.create_publisher(String, ROBOT_DESCRIPTION, latched_qos())
        self.pub_static = self.create_publisher(TFMessage, TF_STATIC, latched_qos())
        self.pub_tf = self.create_publisher(TFMessage, TF, tf_qos())
        # /tf as CDR built from the poses (messages/cdr.py): building the TFMessage and
        # serializing it cost ~380 us a /tf, the closed-form poses and the bytes ~15
        self.tf_cdr = TfMessageCdr([(j.parent, j.child) for j in self.tree.moving])
        self.pub_description.publish(String(data=self.tree.text))
        self.pub_static.publish(TFMessage(transforms=[transform_msg(j, 0.0, Time()) for j in self.tree.fixed]))
        if self.intra_process is not None:  # the plant's bytes, or objects from DDS
            take = lambda data: self.on_state_cdr(data) if isinstance(data, bytes) else self.on_state(data)  # noqa: E731
            self.create_tick_subscription(JointState, JOINT_STATES, take, tick_qos(depth=STATE_BACKLOG))
        else:
            self.create_polled_subscription(
                JointState,
                JOINT_STATES,
                self.on_state_cdr,
                tick_qos(depth=STATE_BACKLOG),
                STATE_POLL_PERIOD_S,
                raw=True,
            )
        self.last_tick: int | None = None
        # a re-sent state (the plant holds tick 0 until the recorder has every topic) gets its
        # /tf again until the recorder's latched status says it is recording: a count of /tf's
        # subscribers would be satisfied by any other (RViz2, ros2 topic echo) before the
        # recorder matched, and the recorder would never get tick 0's /tf
        self.recording = not p["wait_for_recorder"]
        if p["wait_for_recorder"]:
            self.create_subscription(DiagnosticArray, status_topic("recorder"), self.on_recorder_status, latched_qos())
        self.get_logger().info(
            f"state publisher ready: {len(self.tree.moving)} joints on /tf every "
            f"{self.period_ticks} ticks, {len(self.tree.fixed)} fixed on /tf_static"
        )

    def on_recorder_status(self, msg: DiagnosticArray) -> None:
        if announce.says_recording(msg):
            self.recording = True

    def _refuse(self, text: str) -> None:
        self.status.refuse("joint_state", f"{text}; no /tf for it")

    def _due(self, tick: int | None) -> bool:
        """Whether the state of ``tick`` gets a /tf: on the period, and not a re-send the
        recorder has had."""
        return tick is not None and not tick % self.period_ticks and not (tick == self.last_tick and self.recording)

    def on_state_cdr(self, data: bytes, info=None) -> None:
        """A state as its bytes: decoded only when its tick is one to publish /tf for."""
        ns = cdr_stamp_ns(data)
        tick = None if ns is None else self.clock.exact(ns)
        if not self._due(tick):
            return
        try:
            state = read_joint_state(data)
        except CdrError as exc:  # malformed bytes: refused, never applied
            self._refuse(f"undecodable state ({exc})")
            return
        self._publish(tick, state.sec, state.nanosec, state.name, state.position)

    def on_state(self, msg: JointState) -> None:
        tick = self.clock.tick_of(msg.header.stamp)
        if self._due(tick):
            self._publish(tick, msg.header.stamp.sec, msg.header.stamp.nanosec, msg.name, msg.position)

    def _publish(self, tick, sec: int, nanosec: int, names, positions) -> None:
        names = list(names)
        if len(positions) != len(names):
            self._refuse(f"{len(names)} names but {len(positions)} positions")
            return
        q = dict(zip(names, (float(v) for v in positions)))
        missing = [j.name for j in self.tree.moving if j.name not in q]
        if missing:
            self._refuse(f"no position for {missing}")
            return
        bad = [name for name, value in q.items() if not math.isfinite(value)]
        if bad:
            self._refuse(f"non-finite position of {bad}")
            return
        self.last_tick = tick
        self.pub_tf.publish(self.tf_cdr.encode(sec, nanosec, [j.pose(q[j.name]) for j in self.tree.moving]))


def main(args=None) -> int:
    return run_node(StatePublisherNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
