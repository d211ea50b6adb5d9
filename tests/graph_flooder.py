"""A process that floods a running graph with load it must bear (tests/test_flooding.py):
``--subscribers N`` subscriptions of every per-tick topic (best effort, as a viewer or
``ros2 topic echo`` subscribes) that take every message, and a publisher that floods the
user trajectory topic with well-formed trajectories every one of which the trajectory
node must refuse (a joint the arm does not have), at ``--rate`` Hz."""

from __future__ import annotations

import argparse
import signal
import sys
import time


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--subscribers", type=int, default=10)
    ap.add_argument("--rate", type=float, default=1000.0)
    args = ap.parse_args()
    import rclpy
    from builtin_interfaces.msg import Duration
    from rclpy.experimental import EventsExecutor
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from ddarm_control.graph.topics import (
        CLOCK,
        DRIVE_STATE,
        GROUND_TRUTH,
        JOINT_STATES,
        JOINTS,
        USER_TRAJECTORY,
        clock_qos,
        command_topic,
        event_qos,
        tick_qos,
    )
    from ddarm_msgs.msg import ArmState, DriveState, JointCommand

    rclpy.init()
    node = rclpy.create_node("graph_flooder", enable_rosout=False)
    taken: list[int] = []  # per subscription

    def counter(i: int):
        def take(_msg) -> None:
            taken[i] += 1

        return take

    topics = [(JointState, JOINT_STATES), (ArmState, GROUND_TRUTH), (DriveState, DRIVE_STATE)]
    topics += [(JointCommand, command_topic(j)) for j in JOINTS]
    for _ in range(args.subscribers):
        for msg_type, topic in [*topics, (Clock, CLOCK)]:
            taken.append(0)
            qos = clock_qos() if topic == CLOCK else tick_qos("best_effort")
            node.create_subscription(msg_type, topic, counter(len(taken) - 1), qos)
    pub = node.create_publisher(JointTrajectory, USER_TRAJECTORY, event_qos())
    bad = JointTrajectory(
        joint_names=["joint_9"],
        points=[JointTrajectoryPoint(positions=[0.1], time_from_start=Duration(sec=1))],
    )
    stop: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda n, f: stop.append(n))
    executor = EventsExecutor()
    executor.add_node(node)
    print(
        f"graph_flooder: {args.subscribers} x {len(topics) + 1} subscriptions, trajectories at {args.rate:g} Hz",
        flush=True,
    )
    period, next_at, sent = 1.0 / args.rate, time.monotonic(), 0
    while not stop:
        now = time.monotonic()
        if now >= next_at:
            pub.publish(bad)
            sent += 1
            next_at += period
        executor.spin_once(timeout_sec=max(0.0, min(next_at - time.monotonic(), 0.001)))
    starved = sum(1 for n in taken if n == 0)
    print(
        f"graph_flooder: took {sum(taken)} messages, sent {sent} trajectories; "
        f"{starved} of {len(taken)} subscriptions took none",
        flush=True,
    )
    executor.remove_node(node)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
