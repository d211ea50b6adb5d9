"""The controller node: a user's ``Controller`` class in the graph (a thin adapter).

    ros2 run ddarm_control controller --ros-args -p class_path:=computed_torque \
        -p joints:="[joint_1, joint_2, joint_3, joint_4, joint_5, joint_6]"

Subscribes /joint_states, /ddarm/reference and /ddarm/feedforward as the servo nodes do;
publishes one ddarm_msgs/JointCommand per joint of ``joints`` on /ddarm/<joint>/command
for each tick, and /ddarm/<node>/status. The class is imported once, at start, from the
read-only ``class_path`` (no update, topic or service makes the node import code); its
inputs are built with ``controllers.tick_inputs`` exactly as ``ddarm simulate`` builds
them, so both give the same bits. A tick is asked once; a re-sent state gets the answer
already given. An answer that raises, has the wrong shape or is not finite is refused
(status ERROR naming the class and the tick) and nothing is published: the plant faults
those joints (u = 0) until a valid command comes; the node keeps running.
"""

from __future__ import annotations

import json
import sys

import numpy as np
from sensor_msgs.msg import JointState

from ddarm_control.graph.node_parameters import CONTROLLER_PARAMETERS as PARAMETERS
from ddarm_control.trajectories.reference import Sampled
from ddarm_description.indirect_drive import select_arm
from ddarm_description.params import load_arm_params
from ddarm_msgs.msg import FeedforwardTorque, JointCommand, SampledTrajectory

from ..controllers import ControllerError, command_of, make_controller, tick_inputs
from ..graph import conversions as conv
from ..graph.intra_process import GraphNode
from ..graph.parameters import declare_parameters
from ..graph.run import run_node
from ..graph.status import StatusReporter
from ..graph.topics import FEEDFORWARD, JOINT_STATES, REFERENCE, command_topic, latched_reader_qos, tick_qos
from ..ticks import TickClock
from ..trajectories.reference import window_row


class ControllerNode(GraphNode):
    def __init__(self, node_name: str = "controller") -> None:
        super().__init__(node_name)
        p = declare_parameters(self, PARAMETERS)
        self.arm = select_arm(p["arm"], load_arm_params())
        self.names = list(self.arm.joint_names)
        self.clock = TickClock.from_rate(p["control_rate_hz"])
        try:
            options = json.loads(p["options"])
            if not isinstance(options, dict) or not all(isinstance(v, (int, float)) for v in options.values()):
                raise ValueError("expected a JSON object of numbers")
        except ValueError as exc:
            raise ValueError(f"parameter options {p['options']!r}: {exc}") from exc
        if not p["class_path"] or not p["joints"]:
            raise ValueError("parameters class_path and joints are required")
        self.controller = make_controller(
            p["class_path"],
            self.arm,
            tuple(p["joints"]),
            self.clock.period_s,
            np.array(p["design_configuration"], dtype=float),
            options,
        )
        self.joints = list(p["joints"])
        self.require_feedforward = p["require_feedforward"]
        self.status = StatusReporter(self, self.get_name())
        qos = tick_qos(p["qos"])
        self.pubs = [self.create_publisher(JointCommand, command_topic(j), qos) for j in self.joints]
        self.create_subscription(JointState, JOINT_STATES, self.on_state, qos)
        self.create_subscription(SampledTrajectory, REFERENCE, self.on_reference, latched_reader_qos())
        self.create_subscription(FeedforwardTorque, FEEDFORWARD, self.on_feedforward, latched_reader_qos())
        self.reference: Sampled | None = None
        self.reference_id = 0
        self.feedforward: tuple[int, int, int, np.ndarray] | None = None  # (id, start, end, torques)
        self.answered: tuple[int, list[JointCommand]] | None = None
        self.waiting_state: JointState | None = None  # the latest state, waiting for a window
        self.get_logger().info(
            f"controller {type(self.controller).__name__} ({p['class_path']}) ready for {', '.join(self.joints)}"
        )

    def on_reference(self, msg: SampledTrajectory) -> None:
        try:
            self.reference = conv.msg_to_sampled(msg, self.names)
        except ValueError as exc:
            self.status.refuse("reference", str(exc))
            return
        self.reference_id = msg.reference_id
        self._answer_waiting_state()

    def on_feedforward(self, msg: FeedforwardTorque) -> None:
        try:
            self.feedforward = (
                msg.reference_id,
                msg.start_tick,
                msg.end_tick,
                conv.msg_to_feedforward(msg, self.names),
            )
        except ValueError as exc:
            self.status.refuse("feedforward", str(exc))
            return
        self._answer_waiting_state()

    def _answer_waiting_state(self) -> None:
        """The state that waited for this window is answered now, not at its re-send."""
        msg, self.waiting_state = self.waiting_state, None
        if msg is not None:
            self.on_state(msg)

    def on_state(self, msg: JointState) -> None:
        self.waiting_state = None
        tick = self.clock.tick_of(msg.header.stamp)
        if tick is None:
            self.status.refuse("joint_state", "stamp is not a tick's time")
            return
        if self.answered is not None and tick <= self.answered[0]:
            if tick == self.answered[0]:
                for pub, cmd in zip(self.pubs, self.answered[1]):  # a re-sent state: the same answer
                    pub.publish(cmd)
            return
        ref = self.reference  # the latest window of each (trajectory.WindowSchedule)
        row = ref.row(tick) if ref is not None else None
        ff, ff_row = self.feedforward, None
        if ff is not None and ff[0] == self.reference_id:
            ff_row = window_row(ff[1], ff[3].shape[0], ff[2], tick)
        if ref is None or row is None or (self.require_feedforward and ff_row is None):
            self.status.count("waiting_reference" if row is None else "waiting_feedforward")
            self.waiting_state = msg  # answered when the window comes
            return
        if list(msg.name) != self.names or len(msg.position) != 6 or len(msg.velocity) != 6:
            self.status.refuse("joint_state", f"expected position and velocity of {self.names}, got {list(msg.name)}")
            return
        inputs = tick_inputs(
            tick,
            self.clock.period_s,
            msg.position,
            msg.velocity,
            (ref.position[row], ref.velocity[row], ref.acceleration[row]),
            ff[3][ff_row] if ff is not None and ff_row is not None else np.zeros(6),
        )
        try:
            volts = command_of(self.controller, inputs).tolist()
        except ControllerError as exc:
            self.status.refuse(
                "command",
                f"{exc}; nothing published (the plant applies u = 0 after its fault timeout)",
                StatusReporter.ERROR,
            )
            return
        commands = []
        for pub, joint, u in zip(self.pubs, self.joints, volts):
            i = self.names.index(joint)
            cmd = JointCommand(
                joint_name=joint,
                tick=tick,
                voltage=u,
                error=float(inputs.reference_position[i] - inputs.position[i]),
                reference_id=self.reference_id,
            )
            cmd.header.stamp = msg.header.stamp
            pub.publish(cmd)
            commands.append(cmd)
        self.answered = (tick, commands)


def main(args=None) -> int:
    return run_node(ControllerNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
