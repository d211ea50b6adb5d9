"""Why a localhost DDArm graph shares no memory: a subscriber SIGKILLed while it receives
can leave its publisher blocked for ever in Fast DDS's shared-memory transport.

    python tests/bench/shm_kill.py --kills 40                # ROS's LOCALHOST range: shared memory
    python tests/bench/shm_kill.py --kills 40 --ddarm        # ddarm_sim/config/fastdds_localhost.xml

A publisher sends sensor_msgs/JointState at ~2 kHz; each round starts a subscriber, kills
it (SIGKILL) 0-0.3 s after its 50th message, and checks that the publisher still publishes
1.5 s later. When it does not, the publisher's Python stack (faulthandler) is printed and
the run ends with exit status 1; `py-spy dump --native --pid PID` shows the C++ side:
``SharedMemManager::Port::try_push`` waiting in ``interprocess_mutex::lock`` (the dead
subscriber's port lock, which is not robust). Measured on this machine kind with the
LOCALHOST range: stuck after the 4th kill, the 1st and the 10th in three runs; with
``--ddarm``: 25 kills, never stuck. Not a test: it runs as long as it takes and its figure
is a count.
"""

from __future__ import annotations

import argparse
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PUBLISHER = """
import sys, time
import rclpy
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from ddarm_control.graph.run import dump_stacks_on_signal
dump_stacks_on_signal()
rclpy.init()
node = rclpy.create_node("publisher")
pub = node.create_publisher(JointState, "/joint_states", qos_profile_sensor_data)
msg = JointState(name=[f"joint_{i}" for i in range(1, 7)], position=[0.0] * 6, velocity=[0.0] * 6)
beat = open(sys.argv[1], "w")
k = 0
while True:
    pub.publish(msg)
    k += 1
    if k % 100 == 0:
        beat.seek(0)
        beat.write(f"{k:012d}")
        beat.flush()
    time.sleep(0.0005)
"""

SUBSCRIBER = """
import rclpy
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
rclpy.init()
node = rclpy.create_node("subscriber")
seen = [0]
def on_state(msg):
    seen[0] += 1
    if seen[0] == 50:
        print("receiving", flush=True)
node.create_subscription(JointState, "/joint_states", on_state, qos_profile_sensor_data)
rclpy.spin(node)
"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--kills", type=int, default=40)
    ap.add_argument("--ddarm", action="store_true", help="the launcher's localhost profile (no shared memory)")
    ap.add_argument("--domain-id", type=int, help="default: a free one (claimed as a run claims it)")
    args = ap.parse_args()
    from ddarm_control.graph.announce import STACK_DUMP_SIGNAL
    from ddarm_sim.runs.processes import claim_domain, graph_env

    if args.domain_id is None:
        args.domain_id = claim_domain().id
    env = (
        graph_env(args.domain_id)
        if args.ddarm
        else {**os.environ, "ROS_DOMAIN_ID": str(args.domain_id), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    )
    work = Path(tempfile.mkdtemp(prefix="shm_kill-"))
    beat, err = work / "beat", work / "publisher.err"
    beat.write_text("0")
    publisher = subprocess.Popen([sys.executable, "-c", PUBLISHER, str(beat)], env=env, stderr=err.open("w"))

    def beats() -> int:
        return int(beat.read_text() or 0)

    try:
        time.sleep(3.0)
        rng = random.Random(1)
        for kill in range(1, args.kills + 1):
            sub = subprocess.Popen(
                [sys.executable, "-c", SUBSCRIBER],
                env=env,
                stdout=subprocess.PIPE,
                stderr=subprocess.DEVNULL,
                text=True,
            )
            sub.stdout.readline()
            time.sleep(rng.uniform(0.0, 0.3))
            sub.kill()
            sub.wait()
            before = beats()
            time.sleep(1.5)
            if beats() == before:
                print(f"kill {kill}: the publisher is STUCK (pid {publisher.pid}); its stack:", flush=True)
                publisher.send_signal(STACK_DUMP_SIGNAL)
                time.sleep(1.0)
                print(err.read_text())
                return 1
            print(f"kill {kill}: the publisher goes on ({beats()} messages)", flush=True)
        return 0
    finally:
        publisher.kill()


if __name__ == "__main__":
    sys.exit(main())
