"""A publisher of malformed input for a running graph (run as a process beside it):
random byte strings (malformed CDR, published serialized) on the topics the graph's nodes
subscribe to, and well-formed messages whose stamps no tick has, for ``--seconds`` of
wall time. Seeded: the same bytes every run. Prints how many it published.

Paced by the graph, not the wall clock: one round (a message on each topic) for each
tick it sees go by (on /ddarm/joint_1/command, which it does not fuzz), and
``--idle-hz`` rounds a second while no tick comes (start-up, shut-down). So what it
sends per simulated tick is the same on a fast machine and a loaded one, and the
recorder's queues (1000 a topic; the plant runs at most 25 ticks ahead of the
recorder) hold it however long the niced recorder is starved. A flood paced by the
wall clock instead pushes messages out of any queue a starved reader has: that is
tests/test_flooding.py's subject, not this one's."""

from __future__ import annotations

import argparse
import random
import time

#: (topic, type) of what it sends raw bytes on: the per-tick commands, the state, the
#: clock, the recorder's progress, the reference, the feedforward and user trajectories
RAW_TOPICS = (
    "/ddarm/joint_4/command",
    "/joint_states",
    "/clock",
    "/ddarm/recorder/progress",
    "/ddarm/joint_trajectory",
    "/ddarm/reference",
    "/ddarm/feedforward",
    "/ddarm/disturbance",
)


def main() -> int:
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from ddarm_control.graph.conversions import get_message
    from ddarm_control.graph.topics import publisher_qos, tick_qos
    from ddarm_msgs.msg import JointCommand

    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--idle-hz", type=float, default=100.0, help="rounds a second while no tick comes")
    ap.add_argument("--topics", nargs="*", default=list(RAW_TOPICS), help="raw bytes on these (default: all)")
    args = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node("graph_fuzzer")
    types = {
        "/ddarm/joint_4/command": "ddarm_msgs/msg/JointCommand",
        "/joint_states": "sensor_msgs/msg/JointState",
        "/clock": "rosgraph_msgs/msg/Clock",
        "/ddarm/recorder/progress": "rosgraph_msgs/msg/Clock",
        "/ddarm/joint_trajectory": "trajectory_msgs/msg/JointTrajectory",
        "/ddarm/reference": "ddarm_msgs/msg/SampledTrajectory",
        "/ddarm/feedforward": "ddarm_msgs/msg/FeedforwardTorque",
        "/ddarm/disturbance": "ddarm_msgs/msg/Disturbance",
    }
    pubs = []
    for topic in args.topics:
        graph = publisher_qos(topic)
        durability = graph.durability if graph is not None else DurabilityPolicy.VOLATILE
        for reliability in (ReliabilityPolicy.BEST_EFFORT, ReliabilityPolicy.RELIABLE):
            pubs.append(
                node.create_publisher(
                    get_message(types[topic]),
                    topic,
                    QoSProfile(depth=10, reliability=reliability, durability=durability),
                )
            )
    command = node.create_publisher(JointCommand, "/ddarm/joint_4/command", QoSProfile(depth=10))
    # spin_once returns at each of the graph's ticks (a servo's command: one a tick)
    node.create_subscription(JointCommand, "/ddarm/joint_1/command", lambda _raw: None, tick_qos(), raw=True)
    rng = random.Random(args.seed)
    print("graph_fuzzer: publishing", flush=True)
    end = time.monotonic() + args.seconds
    sent = rounds = 0
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=1.0 / args.idle_hz)  # a tick went by, or the idle period
        rounds += 1
        for pub in pubs:
            data = bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 96)))
            pub.publish(b"\x00\x01\x00\x00" + data if rng.random() < 0.5 else data)
            sent += 1
        bad = JointCommand(joint_name="joint_4", tick=rng.randint(0, 2**40), voltage=rng.uniform(-1e6, 1e6))
        bad.header.stamp.sec = rng.randint(0, 2**31 - 1)
        bad.header.stamp.nanosec = rng.randint(0, 10**9 - 1)
        command.publish(bad)
        sent += 1
    print(f"graph_fuzzer: published {sent} in {rounds} rounds", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
