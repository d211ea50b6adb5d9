"""The parameters each of ddarm_control's nodes declares (name, default, unit,
description, bounds): its nodes declare them from here, and the launcher's parameters
files (``ddarm params``) and the docs' parameter table read them here, so the runner never
imports a node. ddarm_sim/graph/node_parameters.py holds the plant's, the recorder's, the
state publisher's and the container's."""

from __future__ import annotations

from ddarm_core import CORES
from ddarm_description.indirect_drive import ARMS

from ..controller import JointServoChoice
from ..feedforward import COMPONENTS
from ..trajectories.reference import WINDOW_OVERLAP, WINDOW_TICKS
from .parameters import Param, field_parameters
from .topics import JOINTS

#: every node that builds the arm's model declares it
ARM_PARAMETER = Param(
    "arm",
    "direct_drive",
    "the arm: the data file's direct drive, or section 4's geared comparison arm",
    choices=ARMS,
    read_only=True,
)

# -- servo_node ----------------------------------------------------------------
SERVO_PARAMETERS = [
    ARM_PARAMETER,
    Param("joint", "joint_1", "the joint this servo drives", choices=JOINTS, read_only=True),
    Param("control_rate_hz", 1000.0, "the plant's tick rate", "Hz", 10.0, 20000.0, read_only=True),
    # what the servo is built from besides the data file: JointServoChoice's fields
    *field_parameters(JointServoChoice),
    Param("require_feedforward", True, "answer a tick only with its feedforward", read_only=True),
    Param("qos", "best_effort", "reliability of per-tick topics", choices=("best_effort", "reliable"), read_only=True),
    Param(
        "publish_servo_state",
        False,
        "also publish /ddarm/<joint>/servo_state every tick (the command already carries u_ff, error and brake)",
        read_only=True,
    ),
    Param(
        "core",
        "",
        "the core that runs the servo law: compiled (ddarm_core) or python ('': DDARM_CORE, else compiled)",
        choices=("", *CORES),
        read_only=True,
    ),
    Param("state_timeout_s", 2.0, "report the plant missing after this long without a state", "s", 0.01, 600.0),
]


# -- servo_node ----------------------------------------------------------------
#: the composed process's own node (``servos``): which servo nodes it runs
COMPOSED_SERVOS_PARAMETERS = [
    Param(
        "joints",
        list(JOINTS),
        "the joints whose servo nodes (servo_<joint>) this process runs; "
        "the others are left to other processes (e.g. a user's controller)",
        choices=JOINTS,
        read_only=True,
        type="string_array",
    ),
]


# -- controller_node -----------------------------------------------------------
CONTROLLER_PARAMETERS = [
    Param(
        "class_path",
        "",
        "the Controller class: package.module:Class or a shipped name (paper, computed_torque); imported once at start",
        read_only=True,
    ),
    Param("joints", [], "the joints it commands", choices=JOINTS, read_only=True, type="string_array"),
    Param("options", "{}", "the class's options as a JSON object of numbers", read_only=True),
    ARM_PARAMETER,
    Param("control_rate_hz", 1000.0, "the plant's tick rate", "Hz", 10.0, 20000.0, read_only=True),
    Param("design_configuration", [0.0] * 6, "configuration gains are designed at", "rad", read_only=True),
    Param("require_feedforward", True, "answer a tick only with the feedforward of its reference", read_only=True),
    Param("qos", "best_effort", "reliability of per-tick topics", choices=("best_effort", "reliable"), read_only=True),
]


# -- feedforward_node ----------------------------------------------------------
FEEDFORWARD_PARAMETERS = [
    ARM_PARAMETER,
    Param("components", "full", "feedforward components (Fig. 12)", choices=COMPONENTS, read_only=True),
    Param("payload_kg", 0.0, "payload in the feedforward's model", "kg", 0.0, 6.0, read_only=True),
]


# -- trajectory_node -----------------------------------------------------------
TRAJECTORY_PARAMETERS = [
    ARM_PARAMETER,
    Param(
        "scenario",
        "",
        "scenario YAML whose reference is published (empty: hold the initial configuration)",
        read_only=True,
    ),
    Param("control_rate_hz", 1000.0, "the plant's tick rate", "Hz", 10.0, 20000.0, read_only=True),
    Param("initial_position", [0.0] * 6, "hold position without a scenario", "rad", read_only=True),
    Param("lead_ticks", 100, "a user trajectory starts this many ticks after now", "", 1, 100000),
    Param("hold_s", 10.0, "length of a hold reference without a scenario", "s", 0.001, 1e6, read_only=True),
    Param(
        "window_ticks",
        WINDOW_TICKS,
        "the reference goes out in windows of this many ticks (and "
        f"{WINDOW_OVERLAP:.0%} more of overlap), each when /clock reaches it",
        "",
        1,
        10**7,
        read_only=True,
    ),
    # a window goes out at most this long after /clock reaches it, and the servos need it
    # only the overlap later (2048 ticks at the default window: 2 s simulated); a user's
    # unstamped trajectory starts lead_ticks after a tick at most this old (20 ticks at
    # 1x real time, inside the 100 of lead_ticks up to 5x). 50 polls a second cost ~1 % of a core
    Param(
        "clock_poll_period_s",
        0.02,
        "wall time between two looks at /clock (the latest tick) and "
        "/ddarm/joint_trajectory: how late a window may go out after its first tick",
        "s",
        0.001,
        1.0,
        read_only=True,
    ),
    Param(
        "controller_name",
        "arm_controller",
        "the FollowJointTrajectory action server is /<controller_name>/follow_joint_trajectory "
        "(joint_trajectory_controller's name in MoveIt's configs; empty: no action server)",
        read_only=True,
    ),
    # ASSUMPTION: 1 s of simulated time to settle after a goal's last point when the goal
    # gives no goal_time_tolerance (the JTC's 0 would wait for ever): joint 1, the slowest,
    # settles in about 1 s after a step (the Fig. 9 rows of the experiments README)
    Param("goal_time_s", 1.0, "a goal's default goal_time_tolerance", "s", 0.001, 3600.0, read_only=True),
    # the JTC's default stopped_velocity_tolerance
    Param(
        "stopped_velocity_tolerance",
        0.01,
        "a goal succeeds only when every joint is slower than this",
        "rad/s",
        0.0,
        100.0,
        read_only=True,
    ),
    # the JTC's default: a goal names every joint
    Param(
        "allow_partial_joints_goal",
        False,
        "a goal may name some joints only: the others hold where the reference has them at its start",
    ),
    # the JTC's action_monitor_rate, 20 Hz, on simulated time
    Param(
        "feedback_period_s", 0.05, "a goal's feedback every this much simulated time", "s", 0.001, 60.0, read_only=True
    ),
    # ASSUMPTION: 50 Hz of simulated time, the rate of /tf and of the live view: a plot's
    # rate (the JTC publishes its state at its update rate; 1 kHz here would be a second
    # reader of every tick's state, decoded)
    Param(
        "controller_state_period_s",
        0.02,
        "~/controller_state (control_msgs/JointTrajectoryControllerState) every this much simulated time; 0: none",
        "s",
        0.0,
        60.0,
        read_only=True,
    ),
]
