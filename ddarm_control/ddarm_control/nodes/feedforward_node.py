"""The feedforward node (eq. 18): torques for each window of the reference, sent ahead of time.

Subscribes:  /ddarm/reference    ddarm_msgs/SampledTrajectory (latched)
Publishes:   /ddarm/feedforward  ddarm_msgs/FeedforwardTorque (latched): tau_r for every
             sample of each reference window (the same ticks and end_tick), so the per-tick
             loop is plant <-> servos only.
             /ddarm/feedforward/status  diagnostic_msgs/DiagnosticArray
Parameters:  components (none | gravity | gravity+damping+coulomb | full), payload_kg.
"""

from __future__ import annotations

import sys

from ddarm_control.graph.node_parameters import FEEDFORWARD_PARAMETERS as PARAMETERS
from ddarm_description.indirect_drive import select_arm
from ddarm_description.params import load_arm_params
from ddarm_msgs.msg import FeedforwardTorque, SampledTrajectory

from ..feedforward import Feedforward
from ..graph import conversions as conv
from ..graph.intra_process import GraphNode
from ..graph.parameters import declare_parameters
from ..graph.run import release_memory, run_node
from ..graph.status import StatusReporter
from ..graph.topics import FEEDFORWARD, REFERENCE, latched_qos, latched_reader_qos


class FeedforwardNode(GraphNode):
    def __init__(self) -> None:
        super().__init__("feedforward")
        p = declare_parameters(self, PARAMETERS)
        self.arm = select_arm(p["arm"], load_arm_params())
        self.names = list(self.arm.joint_names)
        self.model = Feedforward(self.arm, p["components"], p["payload_kg"])
        self.status = StatusReporter(self, "feedforward")
        self.pub = self.create_publisher(FeedforwardTorque, FEEDFORWARD, latched_qos())
        self.create_subscription(SampledTrajectory, REFERENCE, self.on_reference, latched_reader_qos())
        self.get_logger().info(f"feedforward ready: {p['components']}, model payload {p['payload_kg']} kg")

    def on_reference(self, msg: SampledTrajectory) -> None:
        try:
            ref = conv.msg_to_sampled(msg, self.names)
        except ValueError as exc:
            self.status.report(StatusReporter.WARN, f"refused reference: {exc}")
            return
        torque = self.model.torques(ref.position, ref.velocity, ref.acceleration)
        self.pub.publish(
            conv.feedforward_to_msg(
                torque, ref, self.names, msg.reference_id, self.model.components, self.model.add_velocity_term
            )
        )
        self.status.report(
            StatusReporter.OK, f"feedforward for reference {msg.reference_id}: {ref.num_samples} samples", log=False
        )
        del ref, torque, msg
        release_memory()


def main(args=None) -> int:
    return run_node(FeedforwardNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
