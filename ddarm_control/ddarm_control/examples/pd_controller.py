"""Your own controller in DDArm's graph: an example to copy (OWN_CONTROLLER.md).

A controller is a node that answers every /joint_states message with one
ddarm_msgs/JointCommand per joint it controls, stamped with the state's stamp and
carrying its tick. This one is a PD law on each of its joints, following DDArm's
reference:

    u = kp (theta_r - theta) + kv (thetadot_r - thetadot)        (V, amplifier input)

Run it beside a launch that leaves its joints to it (same ROS_DOMAIN_ID):

    ddarm launch step_joint_4 --external joint_4 --domain-id 42
    ROS_DOMAIN_ID=42 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
        ros2 run ddarm_control example_controller --ros-args -p joints:="[joint_4]" \
        -p kp:="[60.0]" -p kv:="[4.0]"

It needs only rclpy, sensor_msgs and ddarm_msgs; it spins on rclpy's EventsExecutor, a
fraction of the default executor's cost per message (on the wall clock, commands in time).
"""

from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from ddarm_msgs.msg import JointCommand, SampledTrajectory

#: the plant's per-tick topics: best effort (it re-sends a state whose answer is late)
TICK_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)
#: the reference, sent in windows (the latest one latched for late joiners); room for 100
#: so that another publisher's messages on the topic cannot push the graph's window out
LATCHED_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class PdController(Node):
    def __init__(self) -> None:
        super().__init__("pd_controller")
        self.joints = list(self.declare_parameter("joints", ["joint_4"]).value)
        self.kp = list(self.declare_parameter("kp", [60.0]).value)  # V/rad
        self.kv = list(self.declare_parameter("kv", [4.0]).value)  # V s/rad
        if not len(self.joints) == len(self.kp) == len(self.kv):
            raise ValueError(f"joints, kp and kv need one entry per joint: {self.joints}, {self.kp}, {self.kv}")
        self.reference: SampledTrajectory | None = None
        self.commands = {j: self.create_publisher(JointCommand, f"/ddarm/{j}/command", TICK_QOS) for j in self.joints}
        self.create_subscription(SampledTrajectory, "/ddarm/reference", self.on_reference, LATCHED_QOS)
        self.create_subscription(JointState, "/joint_states", self.on_state, TICK_QOS)
        self.get_logger().info(f"PD controller of {self.joints}: kp {self.kp} V/rad, kv {self.kv} V s/rad")

    def on_reference(self, msg: SampledTrajectory) -> None:
        self.reference = msg

    def on_state(self, msg: JointState) -> None:
        ref = self.reference
        if ref is None:  # no reference yet: do not answer (the plant holds the tick)
            return
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        tick, off_tick = divmod(stamp_ns, round(ref.period * 1e9))
        if off_tick:  # not a tick's time: not the plant's state
            return
        n = max(tick - ref.start_tick, 0)
        if n >= ref.num_samples:
            if ref.start_tick + ref.num_samples - 1 < ref.end_tick:
                return  # a window of a longer reference: the next window is on its way
            n = ref.num_samples - 1  # after the end the last sample holds
        width = len(ref.joint_names)
        for joint, kp, kv in zip(self.joints, self.kp, self.kv):
            i, c = list(msg.name).index(joint), list(ref.joint_names).index(joint)
            error = ref.position[n * width + c] - msg.position[i]
            u = kp * error + kv * (ref.velocity[n * width + c] - msg.velocity[i])
            cmd = JointCommand(joint_name=joint, tick=tick, voltage=u, error=error, reference_id=ref.reference_id)
            cmd.header.stamp = msg.header.stamp
            self.commands[joint].publish(cmd)


def main(args=None) -> int:
    rclpy.init(args=args)
    node = PdController()
    executor = EventsExecutor()
    executor.add_node(node)
    try:
        while rclpy.ok():  # spin_once: rclpy 7.1.6's EventsExecutor.spin() delivers nothing here
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.remove_node(node)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
