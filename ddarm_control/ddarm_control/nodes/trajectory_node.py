"""The trajectory node: publishes the scenario's reference; takes user trajectories.

Publishes:  /ddarm/reference        ddarm_msgs/SampledTrajectory (latched), sampled at
            the plant's ticks for the whole run.
            /ddarm/trajectory/status diagnostic_msgs/DiagnosticArray
Subscribes: /ddarm/joint_trajectory trajectory_msgs/JointTrajectory: validated by
            ddarm_control.validation (bad ones are refused with the reasons, logged
            and on the status topic; the node keeps running); a good one becomes a
            new reference starting ``lead_ticks`` after the current tick.
            /clock                  rosgraph_msgs/Clock: the current tick, taken once when an
                                    unstamped trajectory arrives (a stamped one gives it)
Parameters: scenario (path of the scenario YAML whose reference to publish).
"""
from __future__ import annotations

import sys

import numpy as np
from .intra_process import GraphNode
from rosgraph_msgs.msg import Clock
from trajectory_msgs.msg import JointTrajectory

from ddarm_description.indirect_drive import ARMS, select_arm
from ddarm_description.params import load_arm_params

from ..feedforward import Feedforward
from ..trajectory import Sampled, follow_on, load_reference_spec
from ..validation import check_reference, oversized_trajectory, validate_points
from . import conversions as conv
from .common import (CLOCK, REFERENCE, USER_TRAJECTORY, Param, StatusReporter, clock_qos,
                     declare_parameters, event_qos, latched_qos, release_memory, run_node)

PARAMETERS = [
    Param("arm", "direct_drive", "the arm: the data file's direct drive, or section 4's geared "
          "comparison arm", choices=ARMS, read_only=True),
    Param("scenario", "", "scenario YAML whose reference is published (empty: hold the initial "
                          "configuration)", read_only=True),
    Param("control_rate_hz", 1000.0, "the plant's tick rate", "Hz", 10.0, 20000.0, read_only=True),
    Param("initial_position", [0.0] * 6, "hold position without a scenario", "rad", read_only=True),
    Param("lead_ticks", 100, "a user trajectory starts this many ticks after now", "", 1, 100000),
    Param("hold_s", 10.0, "length of a hold reference without a scenario", "s", 0.001, 1e6, read_only=True),
]


class TrajectoryNode(GraphNode):
    def __init__(self) -> None:
        super().__init__("trajectory")
        p = declare_parameters(self, PARAMETERS)
        self.p = p
        self.arm = select_arm(p["arm"], load_arm_params())
        self.names = list(self.arm.joint_names)
        self.status = StatusReporter(self, "trajectory")
        self.period_s = int(round(1e9 / p["control_rate_hz"])) * 1e-9
        self.tick = 0
        self.reference_id = 0
        self.pub = self.create_publisher(conv.SampledTrajectory, REFERENCE, latched_qos())
        # raw: the size is checked before rclpy builds a Python object per point
        self.create_subscription(JointTrajectory, USER_TRAJECTORY, self.on_user_trajectory_bytes,
                                 event_qos(), raw=True)
        self.pending: list[JointTrajectory] = []
        self.clock_sub = None        # /clock only while a user trajectory waits for "now"
        self.feedforward = Feedforward(self.arm, "full")     # the torques a reference needs
        if p["scenario"]:
            ref = load_reference_spec(p["scenario"]).sampled_reference(self.arm)
        else:
            q0 = np.array(p["initial_position"], dtype=float)
            n = int(round(p["hold_s"] / self.period_s)) + 1
            ref = Sampled(0, self.period_s, np.tile(q0, (n, 1)), np.zeros((n, 6)), np.zeros((n, 6)))
        self.current = ref
        self.publish(ref)
        self.get_logger().info(f"trajectory ready: reference of {ref.num_samples} samples")

    def publish(self, ref: Sampled) -> None:
        self.reference_id += 1
        self.pub.publish(conv.sampled_to_msg(ref, self.names, self.reference_id))
        release_memory()

    def on_clock(self, msg: Clock) -> None:
        """The current tick, then the waiting trajectories; /clock (1 kHz) is not kept
        subscribed: taking every tick would cost this node a quarter of a core."""
        self.tick = int(round((msg.clock.sec + msg.clock.nanosec * 1e-9) / self.period_s))
        self._take_pending()

    def _take_pending(self) -> None:
        """Stop waiting for /clock and accept the trajectories that waited for it."""
        if self.clock_sub is None:
            return
        self.destroy_subscription(self.clock_sub)
        self.destroy_timer(self.fallback)
        self.clock_sub = None
        pending, self.pending = self.pending, []
        for traj in pending:
            self.accept(traj)

    def on_user_trajectory_bytes(self, data: bytes, info: dict | None = None) -> None:
        reason = oversized_trajectory(len(data))
        if reason:
            self._refuse([reason])
            return
        from rclpy.serialization import deserialize_message
        self.on_user_trajectory(deserialize_message(data, JointTrajectory))

    def on_user_trajectory(self, msg: JointTrajectory) -> None:
        if msg.header.stamp.sec or msg.header.stamp.nanosec:        # stamped: that is "now"
            self.tick = int(round((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9) / self.period_s))
            self.accept(msg)
            return
        self.pending.append(msg)
        if self.clock_sub is None:
            self.clock_sub = self.create_subscription(Clock, CLOCK, self.on_clock, clock_qos())
            self.fallback = self.create_timer(0.5, self._no_clock_fallback)

    def _no_clock_fallback(self) -> None:
        """Without a running plant (no /clock), take the trajectory from the last tick known."""
        self._take_pending()

    def accept(self, msg: JointTrajectory) -> None:
        names, times, points = conv.joint_trajectory_points(msg)
        traj, reasons = validate_points(names, times, points, self.arm, self.feedforward.torque)
        if traj is None:
            self._refuse(reasons)
            return
        start = self.tick + self.p["lead_ticks"]
        ref = follow_on(self.current, start, traj.times_s, traj.positions, traj.velocities)
        t = np.arange(ref.num_samples) * ref.period_s
        reasons = check_reference(t, ref.position, ref.velocity, ref.acceleration, self.arm,
                                  self.feedforward.torques)
        if reasons:
            self._refuse(reasons)
            return
        self.current = ref
        self.publish(self.current)
        self.status.report(StatusReporter.OK, f"accepted trajectory of {len(traj.times_s)} points "
                                              f"from tick {start} as reference {self.reference_id}")

    def _refuse(self, reasons: list[str]) -> None:
        self.status.count("refused_trajectories")
        self.status.report(StatusReporter.WARN, "refused trajectory: " + "; ".join(reasons),
                           reasons=" | ".join(reasons))


def main(args=None) -> int:
    # single-threaded: the EventsExecutor of rclpy 7.1.6 fails on raw subscriptions
    return run_node(TrajectoryNode, args=args, executor_kind="single")


if __name__ == "__main__":
    sys.exit(main())
