"""Same bits through the graph for each feature a scenario can switch on: a launched run
equals ``ddarm simulate`` of the same file, field by field (np.array_equal), with a
disturbance, a payload (plant and feedforward), the lag compensator, a joint's own
damping, two joints with full feedforward, and section 4's geared arm."""

from __future__ import annotations

import pytest

from ddarm_sim.runs.launch import Launcher
from ddarm_sim.runs.scenario import find_scenario, load_scenario
from ddarm_sim.testing import SAME_BITS, TAPE_FIELDS, assert_same_bits, scenario_variant

pytestmark = pytest.mark.ros
FIELDS = (*TAPE_FIELDS, "reference_position")


VARIANTS = {
    "disturbance": (
        "step_joint_4",
        {"disturbance": {"joint_torque_nm": [0.0, 0.0, 0.0, 2.0, 0.0, 0.0], "start_s": 0.2}},
    ),
    "payload": ("step_joint_4", {"plant": {"payload_kg": 2.0}, "feedforward": {"payload_kg": 2.0}}),
    "lag_compensator": ("step_joint_4", {"controller": {"joints": {"joint_4": {"lag_compensator": True}}}}),
    "own_damping": ("fig9_joint_1_overdamped", {"duration_s": 0.8}),
    "two_joints_full": ("two_joints_4_6_full", {"duration_s": 1.0}),
    "geared_arm": ("indirect_drive_step_joint_1", {"duration_s": 0.6}),
}


#: node parameters that are not scenario keys, set over a launched run's
NODE_PARAMS = {
    "reliable_qos_and_servo_state": (
        "step_joint_4",
        {
            "plant": {"qos": "reliable"},
            **{f"servo_joint_{i}": {"qos": "reliable", "publish_servo_state": True} for i in range(1, 7)},
        },
    ),
}


@pytest.mark.parametrize("name", list(VARIANTS))
def test_a_feature_switched_on_keeps_the_graph_equal_to_simulate(tmp_path, name):
    base, changes = VARIANTS[name]
    path = scenario_variant(tmp_path, base, **changes)
    # the container layout (the fastest): a feature acts in a node's code, the same in
    # every layout; messages between processes: the node-parameter case below, composed
    result = Launcher(path, tmp_path / "run", layout="container", quiet=True, node_params=SAME_BITS).run()
    assert result.exit_code == 0
    assert result.coverage is not None and result.coverage.complete, result.coverage
    assert_same_bits(result.bag, path, FIELDS)


@pytest.mark.parametrize("name", list(NODE_PARAMS))
def test_node_parameters_keep_the_graph_equal_to_simulate(tmp_path, name):
    """Per-tick topics reliable, and every servo's internal signals on
    /ddarm/<joint>/servo_state: the same bits, and each tick's servo state is the command
    that servo sent for it."""
    base, params = NODE_PARAMS[name]
    path = find_scenario(base)
    params = {**params, "plant": {**SAME_BITS["plant"], **params.get("plant", {})}}
    result = Launcher(path, tmp_path / "run", quiet=True, node_params=params).run()
    assert result.exit_code == 0
    assert result.coverage is not None and result.coverage.complete, result.coverage
    assert_same_bits(result.bag, path, FIELDS)
    from ddarm_sim.recording.bag import read_messages

    n = load_scenario(path).num_ticks
    for joint in ("joint_1", "joint_4", "joint_6"):
        states = {int(m.tick): m for _, _, m in read_messages(result.bag, {f"/ddarm/{joint}/servo_state"})}
        commands = {int(m.tick): m for _, _, m in read_messages(result.bag, {f"/ddarm/{joint}/command"})}
        assert set(range(n)) <= set(states), f"{joint}: servo states missing"
        for k in range(n):
            assert (states[k].voltage, states[k].error, states[k].feedforward) == (
                commands[k].voltage,
                commands[k].error,
                commands[k].feedforward,
            ), (joint, k)
