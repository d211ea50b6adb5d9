"""The composed servos process (``servos``) between real processes: it subscribes to
the shared inputs once and every one of its six nodes answers each state."""

from __future__ import annotations

import numpy as np
import pytest
from sensor_msgs.msg import JointState

from ddarm_control.controller import ControllerSpec, servo_config
from ddarm_control.graph.conversions import sampled_to_msg
from ddarm_control.graph.topics import command_topic, latched_qos, tick_qos
from ddarm_control.trajectories.reference import Sampled
from ddarm_description.params import load_arm_params
from ddarm_msgs.msg import JointCommand, SampledTrajectory
from ddarm_sim.nodes.conversions import stamp

pytestmark = pytest.mark.ros
PARAMS = load_arm_params()
NAMES = list(PARAMS.joint_names)


def test_composed_servos_take_the_state_once_and_all_six_answer(ros_domain):
    servos = ros_domain.start("ddarm_control", "servos", params={"require_feedforward": False})
    assert servos.wait_for_output("servo joint_6 ready", timeout=120), servos.log()
    probe = ros_domain.probe
    commands = {j: probe.subscribe(JointCommand, command_topic(j), tick_qos()) for j in NAMES}
    ref_pub = probe.node.create_publisher(SampledTrajectory, "/ddarm/reference", latched_qos())
    js_pub = probe.node.create_publisher(JointState, "/joint_states", tick_qos())
    q = np.radians([0.0, 45.0, 0.0, 0.0, 0.0, 0.0])
    n = 10
    ref = Sampled(0, 1e-3, np.tile(q, (n, 1)), np.zeros((n, 6)), np.zeros((n, 6)))
    ref_pub.publish(sampled_to_msg(ref, NAMES, 1))
    # one subscription for the six nodes: the process takes each state once
    assert probe.wait_for_subscribers(js_pub, 1, timeout=30)
    probe.spin_for(1.0)  # discovery settles; no second subscription
    assert js_pub.get_subscription_count() == 1

    def answered(k):
        return all(any(c.tick == k for c in commands[j]) for j in NAMES)

    for k in range(3):
        state = JointState(name=NAMES, position=(q + 0.01).tolist(), velocity=[0.0] * 6)
        state.header.stamp = stamp(k, 1_000_000)
        assert probe.spin_until(lambda: (js_pub.publish(state), answered(k))[1], timeout=30), {
            j: [c.tick for c in commands[j]] for j in NAMES
        }
    # each node answered with its own joint's law: the error is the reference minus the
    # reading, and at zero speed and no feedforward the voltage is that joint's own Kp e
    # (Kp of each joint from its own design, clipped to the position-signal range)
    kps = {j: servo_config(PARAMS, ControllerSpec(), j, np.zeros(6)) for j in NAMES}  # the default design configuration
    assert len({round(c.kp, 9) for c in kps.values()}) == 6  # six different laws
    for j in NAMES:
        c = next(c for c in commands[j] if c.tick == 2)
        assert c.joint_name == j
        assert c.error == pytest.approx(-0.01, abs=1e-12)
        cfg = kps[j]
        u = max(min(cfg.kp * -0.01, cfg.position_signal_limit), -cfg.position_signal_limit)
        assert c.voltage == pytest.approx(u, rel=1e-9), j
