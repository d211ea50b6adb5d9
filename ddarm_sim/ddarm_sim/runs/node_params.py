"""What each node of a launched graph gets (ROS-free but for the nodes' declarations):
the parameters file of a scenario's run (``node_parameters``), compiled from the scenario
and the layout, and checked against what each node declares (``check_against_declarations``),
so ``ddarm launch``, ``ddarm params`` and a hand-started graph use the same file.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Literal, get_args

from ddarm_description.params import load_arm_params
from ddarm_description.strict_yaml import to_parameters
from ddarm_sim.runs.plan import run_plan
from ddarm_sim.runs.scenario import ControllerChoice, Scenario

#: the graph's topics and types, recorded from the start (the recorder subscribes first)
GRAPH_TOPICS = [
    "/clock:rosgraph_msgs/msg/Clock",
    "/joint_states:sensor_msgs/msg/JointState",
    "/ddarm/ground_truth:ddarm_msgs/msg/ArmState",
    "/ddarm/drive_state:ddarm_msgs/msg/DriveState",
    "/ddarm/reference:ddarm_msgs/msg/SampledTrajectory",
    "/ddarm/feedforward:ddarm_msgs/msg/FeedforwardTorque",
    "/robot_description:std_msgs/msg/String",
    "/tf_static:tf2_msgs/msg/TFMessage",
    "/tf:tf2_msgs/msg/TFMessage",
    *[f"/ddarm/joint_{i}/command:ddarm_msgs/msg/JointCommand" for i in range(1, 7)],
    *[
        f"/ddarm/{n}/status:diagnostic_msgs/msg/DiagnosticArray"
        for n in ("plant", "feedforward", "trajectory", "state_publisher", *[f"servo_joint_{i}" for i in range(1, 7)])
    ],
]


#: /tf in a launched run: 50 Hz of simulated time (a bag stays small: 6 transforms per
#: message; smooth enough for a viewer or an animation at 25 fps)
STATE_PUBLISHER_RATE_HZ = 50.0

#: a recorded lockstep run: the plant runs at most this many ticks ahead of the latest
#: /joint_states the recorder has written (the plant's recorder_window_ticks). It bounds
#: every message between the plant and the recorder's bag, in the transport too: 25 ticks
#: of at most 16 per-tick topics (with servo_state) is 400 messages of < 1 kB, inside the
#: recorder's queues (1000 a topic) and Fast DDS's shared-memory segment (512 kB) and port
#: queue, so none overflows when the low-priority recorder is starved. 25 ms of simulated
#: time at 1 kHz, about two of the recorder's batches (10 ms + the take): a recorder that
#: keeps up holds a run rarely (feedforward_joint_4_full: 1 hold in 3000 ticks).
RECORDER_WINDOW_TICKS = 25


#: how the graph's nodes are laid out in processes (ddarm_sim/README.md, "Layouts")
Layout = Literal["container", "composed", "separate"]
LAYOUTS: tuple[str, ...] = get_args(Layout)


def default_layout(realtime: bool) -> Layout:
    """``ddarm launch``'s layout when none is given: composed in lockstep (a node that dies
    is one process, each node its own log), the container on the wall clock, the one
    layout whose own servos answer each tick within the period (tests/bench/README.md)."""
    return "container" if realtime else "composed"


LAYOUT_WORDS = {
    "container": "every node in one process (container)",
    "composed": "servos composed",
    "separate": "one process per servo",
}


def node_parameters(
    s: Scenario, scenario_path: Path, bag: Path | None, layout: Layout = "composed", external: tuple[str, ...] = ()
) -> dict[str, dict]:
    """Per-node parameters (a ROS 2 params file) from the scenario. ``layout`` (LAYOUTS):
    "composed", the servos run as one process (``servos``), which subscribes to
    /joint_states once; "separate", one process per servo node; "container", every node
    in one process (a ``container`` entry names them), delivered without DDS.
    ``external``: joints commanded by a controller the launcher does not start (no DDArm
    servo for them). A parameter left unset (None, or an empty list) is not written:
    its node then uses its declared default."""
    arm = load_arm_params()
    unknown = [j for j in external if j not in arm.joint_names]
    if unknown:
        raise ValueError(f"external joints {unknown} are not joints of the arm {list(arm.joint_names)}")
    if layout not in LAYOUTS:
        raise ValueError(f"layout {layout!r}: one of {LAYOUTS}")
    composed = layout != "separate"
    own = own_servo_joints(s, external)
    taken = [j for c in s.controllers for j in c.joints if j in external]
    if taken:
        raise ValueError(f"joints {taken} are both external and the scenario's controllers'")
    rate = float(s.control_rate_hz)
    d = s.disturbance
    plan = run_plan(s)  # simulate's too
    cfg = plan.plant
    plant = {
        "control_rate_hz": rate,
        "initial_position": s.q0.tolist(),
        **to_parameters(cfg, skip=("control_period_s",)),  # the plant node builds the same PlantConfig
        "duration_s": s.duration_s,
        # DDArm's own subscribers of /joint_states; an external controller is waited for by
        # its commands (the recorder's ready topics include them, the lockstep's tick 0 too)
        "min_subscribers": ((1 if composed else len(own)) if own else 0) + len(s.controllers) + (1 if bag else 0),
        "wait_for_recorder": bag is not None,
        "arm": s.arm,
        "external_joints": list(external),
        # in a container the recorder writes each message as it is published: nothing to wait for
        "recorder_window_ticks": RECORDER_WINDOW_TICKS if bag is not None and layout != "container" else 0,
    }
    if d is not None:
        plant.update(
            disturbance_frame=d.frame,
            disturbance_point=list(d.point_m),
            disturbance_force=list(d.force_n),
            disturbance_torque=list(d.joint_torque_nm),
            disturbance_start_s=d.start_s,
        )
    params = {
        "plant": plant,
        "feedforward": {"components": s.feedforward.components, "payload_kg": s.feedforward.payload_kg, "arm": s.arm},
        "trajectory": {"scenario": str(scenario_path.resolve()), "control_rate_hz": rate, "arm": s.arm},
        "state_publisher": {
            "control_rate_hz": rate,
            "wait_for_recorder": bag is not None,
            "period_ticks": max(1, round(rate / STATE_PUBLISHER_RATE_HZ)),
        },
    }
    if composed and own:
        params["servos"] = {"joints": own}
    for name, choice in controller_nodes(s):
        params[name] = {
            "class_path": choice.class_path,
            "joints": list(choice.joints),
            "options": json.dumps(choice.options),
            "arm": s.arm,
            "control_rate_hz": rate,
            "design_configuration": s.q_design.tolist(),
        }
    for joint in own:
        params[f"servo_{joint}"] = {
            "joint": joint,
            "control_rate_hz": rate,
            **to_parameters(plan.servos[joint]),
            "arm": s.arm,
            "core": cfg.core,
        }
    if layout == "container":
        params["container"] = {
            "nodes": [
                *(["recorder"] if bag is not None else []),
                "trajectory",
                "state_publisher",
                "feedforward",
                *(["servos"] if own else []),
                *(name for name, _ in controller_nodes(s)),
                "plant",
            ]
        }
    if bag is not None:
        per_tick = [
            "/clock",
            "/joint_states",
            "/ddarm/ground_truth",
            "/ddarm/drive_state",
            *[f"/ddarm/{j}/command" for j in arm.joint_names],
        ]
        params["recorder"] = {
            "output": str(bag),
            "topics": GRAPH_TOPICS,
            "all_topics": True,
            "sim_time": True,
            "tick_period_s": 1.0 / rate,
            "tick_topics": per_tick,
            # the run starts once each of these has reached the recorder: the
            # per-tick topics, the latched reference and feedforward (which
            # a later reference would replace before a slow discovery got it)
            # and /tf (every Nth tick: the bag has it from tick 0)
            "ready_topics": [*per_tick, "/ddarm/reference", "/ddarm/feedforward", "/tf"],
        }
    params = {node: {k: v for k, v in values.items() if v is not None and v != []} for node, values in params.items()}
    check_against_declarations(params)
    return params


def record_servo_states(params: dict[str, dict]) -> None:
    """A servo node that publishes its signals (``publish_servo_state``): the recorder
    subscribes to its /ddarm/<joint>/servo_state from the start, counts it as a per-tick
    topic and waits for it before it says recording (the plant holds tick 0 until then),
    so the bag has it from tick 0."""
    from ddarm_control.graph.topics import servo_state_topic  # rclpy's types: imported on use

    recorder = params.get("recorder")
    topics = [
        servo_state_topic(node.removeprefix("servo_"))
        for node, values in params.items()
        if node.startswith("servo_joint_") and values.get("publish_servo_state")
    ]
    if recorder is None or not topics:
        return
    recorder["topics"] = [*recorder["topics"], *(f"{t}:ddarm_msgs/msg/ServoState" for t in topics)]
    recorder["tick_topics"] = [*recorder["tick_topics"], *topics]
    recorder["ready_topics"] = [*recorder["ready_topics"], *topics]


def own_servo_joints(s: Scenario, external: tuple[str, ...]) -> list[str]:
    """The joints DDArm's servo nodes drive: neither external nor a ``controllers`` entry's."""
    return [j for j in s.servo_joints if j not in external]


def controller_nodes(s: Scenario) -> list[tuple[str, ControllerChoice]]:
    """The node name of each of the scenario's ``controllers`` (controller_1, ...)."""
    return [(f"controller_{i}", c) for i, c in enumerate(s.controllers, 1)]


def node_declarations() -> dict[str, list]:
    """Each node of the graph (the servos as ``servo_joint_i``) and the parameters it
    declares: the one table of them (the launcher's check, the docs' parameter table)."""
    from ddarm_control.graph import node_parameters as control
    from ddarm_sim.graph import node_parameters as sim

    return {
        "container": sim.CONTAINER_PARAMETERS,
        "plant": sim.PLANT_PARAMETERS,
        "servo_joint_i": control.SERVO_PARAMETERS,
        "servos": control.COMPOSED_SERVOS_PARAMETERS,
        "controller_i": control.CONTROLLER_PARAMETERS,
        "feedforward": control.FEEDFORWARD_PARAMETERS,
        "trajectory": control.TRAJECTORY_PARAMETERS,
        "recorder": sim.RECORDER_PARAMETERS,
        "state_publisher": sim.STATE_PUBLISHER_PARAMETERS,
        "foxglove_view": sim.VIEW_PARAMETERS,
    }


def check_against_declarations(params: dict[str, dict]) -> None:
    """Every key of a parameters file is a parameter its node declares (rclpy would ignore
    a misspelt one silently)."""
    declared = node_declarations()
    for node, values in params.items():
        kind = (
            "servo_joint_i"
            if node.startswith("servo_joint_")
            else "controller_i"
            if node.startswith("controller_")
            else node
        )
        names = {p.name for p in declared.get(kind, [])}
        unknown = sorted(set(values) - names)
        if unknown:
            raise ValueError(f"parameters for {node} name undeclared parameters {unknown}")
