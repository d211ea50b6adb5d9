"""The parameters each of ddarm_sim's nodes declares (name, default, unit, description,
bounds): its nodes declare them from here, and the launcher's parameters files (``ddarm
params``) and the docs' parameter table read them here, so the runner never imports a
node. ddarm_control/graph/node_parameters.py holds the servos', the controller's, the
feedforward's and the trajectory node's."""

from __future__ import annotations

from typing import get_args

from ddarm_control.graph.node_parameters import ARM_PARAMETER
from ddarm_control.graph.parameters import Param, config_from, field_parameters
from ddarm_control.graph.topics import JOINTS, RECORDER_PROGRESS
from ddarm_control.ticks import TickClock
from ddarm_sim.plant.config import PlantConfig
from ddarm_sim.plant.disturbance import Disturbance
from ddarm_sim.stepping.driver import PlantMode, Timing

# -- plant_node ----------------------------------------------------------------
PLANT_PARAMETERS = [
    ARM_PARAMETER,
    Param("control_rate_hz", 1000.0, "control (tick) rate", "Hz", 10.0, 20000.0, read_only=True),
    Param(
        "mode",
        "lockstep",
        "lockstep: advance when all commands arrived; realtime: wall clock",
        choices=get_args(PlantMode),
        read_only=True,
    ),
    # what the plant is built from: PlantConfig's fields, their names, types and defaults
    *field_parameters(PlantConfig, skip=("control_period_s",), choices={"locked_joints": JOINTS}),
    Param("initial_position", [0.0] * 6, "initial joint angles", "rad", read_only=True),
    Param("duration_s", 0.0, "simulated time after which the plant stops (0: never)", "s", 0.0, 1.0e7, read_only=True),
    Param(
        "resend_timeout_s",
        0.01,
        "re-send the state when commands are missing this long (then after "
        "twice the last gap, up to fault_timeout_s / 4)",
        "s",
        0.001,
        10.0,
    ),
    Param("fault_timeout_s", 1.0, "declare missing commands a fault after this long", "s", 0.01, 60.0),
    Param("startup_timeout_s", 60.0, "wait this long for the first complete tick", "s", 0.1, 600.0),
    Param("command_max_age_s", 0.01, "realtime mode: a command older than this is a fault", "s", 0.0001, 10.0),
    Param("qos", "best_effort", "reliability of per-tick topics", choices=("best_effort", "reliable"), read_only=True),
    Param("publish_ground_truth", True, "publish /ddarm/ground_truth and /ddarm/drive_state", read_only=True),
    Param(
        "min_subscribers",
        0,
        "publish tick 0 only when /joint_states has this many subscribers "
        "(the launcher: the servos process or six servo processes, + the recorder)",
        "",
        0,
        1000,
        read_only=True,
    ),
    Param(
        "wait_for_recorder",
        False,
        "hold tick 0 (re-sending it) until the recorder reports on "
        "/ddarm/recorder/status that it receives every per-tick topic",
        read_only=True,
    ),
    Param(
        "recorder_window_ticks",
        0,
        "lockstep: publish no tick more than this many ahead of the "
        f"latest one the recorder has written ({RECORDER_PROGRESS}; 0: no flow control)",
        "",
        0,
        1_000_000,
        read_only=True,
    ),
    Param(
        "recorder_timeout_s",
        10.0,
        "give the flow control up when the recorder reports nothing this long while the plant waits for it",
        "s",
        0.1,
        600.0,
    ),
    Param("disturbance_frame", "", "scenario disturbance: model frame of the force", read_only=True),
    Param("disturbance_point", [0.0, 0.0, 0.0], "scenario disturbance: point in that frame", "m", read_only=True),
    Param("disturbance_force", [0.0, 0.0, 0.0], "scenario disturbance: force, base axes", "N", read_only=True),
    Param("disturbance_torque", [0.0] * 6, "scenario disturbance: joint torques", "N m", read_only=True),
    Param(
        "disturbance_start_s",
        None,
        "scenario disturbance: start time (not set: none)",
        "s",
        0.0,
        1e7,
        read_only=True,
        type="double",
    ),
    Param(
        "external_joints",
        [],
        "joints commanded by a controller outside DDArm's launch (named in "
        "the start-up messages: the plant holds tick 0 until their commands come)",
        choices=JOINTS,
        read_only=True,
        type="string_array",
    ),
    Param(
        "progress_period_s",
        1.0,
        "report progress (status and log) every this much simulated time (0: never)",
        "s",
        0.0,
        1e6,
        read_only=True,
    ),
]


# -- recorder_node -------------------------------------------------------------
RECORDER_PARAMETERS = [
    Param("output", "", "bag directory to create (must not exist)", read_only=True),
    Param("topics", [], "topics to record, as name:pkg/msg/Type", read_only=True, type="string_array"),
    Param("all_topics", True, "also record every topic discovered", read_only=True),
    Param("flush_period_s", 1.0, "write everything to disk this often", "s", 0.05, 60.0, read_only=True),
    # ASSUMPTION: 300 s of log time a file. The MCAP writer holds ~250 B per chunk until
    # its file closes and the recorder ends a chunk at each flush and each MiB: at 0.07x
    # real time (the slowest composed graph measured) a file's indexes stay under ~2 MB
    Param(
        "max_file_duration_s",
        300.0,
        "start the bag's next file (bag_1.mcap, ..) after this much "
        "log time, as rosbag2's --max-bag-duration: memory does not grow with the recording "
        "(0: one file)",
        "s",
        0.0,
        1.0e9,
        read_only=True,
    ),
    Param("discovery_period_s", 0.2, "how often to look for new topics", "s", 0.01, 60.0, read_only=True),
    Param(
        "ready_topics",
        [],
        "announce 'recording' on /ddarm/recorder/status once each of these "
        "has delivered a message (none: at once; the lockstep plant waits for it)",
        read_only=True,
        type="string_array",
    ),
    Param(
        "tick_topics",
        [],
        "the per-tick topics (stamped with their tick's time, one message a tick)",
        read_only=True,
        type="string_array",
    ),
    Param(
        "coverage_topics",
        [],
        "the per-tick topics whose every tick the closing line accounts for (none: every tick_topics; "
        "a realtime run's commands answer the states they get, not every tick)",
        read_only=True,
        type="string_array",
    ),
    Param(
        "tick_period_s",
        0.0,
        "the control period: check that every tick of the tick_topics is "
        "in the bag, and say so when closing (0: no check)",
        "s",
        0.0,
        10.0,
        read_only=True,
    ),
    Param(
        "sim_time",
        False,
        "log times are simulated: the stamp of /clock and of each tick_topics "
        "message, the last /clock (0 before it) for the others; otherwise the "
        "receive time of every message",
        read_only=True,
    ),
]


# -- state_publisher_node ------------------------------------------------------
STATE_PUBLISHER_PARAMETERS = [
    Param("control_rate_hz", 1000.0, "the plant's tick rate", "Hz", 10.0, 20000.0, read_only=True),
    Param(
        "period_ticks", 20, "publish /tf for every this many ticks (20 at 1 kHz: 50 Hz)", "", 1, 100000, read_only=True
    ),
    Param("urdf", "", "URDF file (empty: the package's ddarm.urdf)", read_only=True),
    Param(
        "wait_for_recorder",
        False,
        "publish /tf again for each re-sent state until the recorder's latched "
        "status says it is recording (so a recorded run has /tf from tick 0, whoever else subscribes /tf)",
        read_only=True,
    ),
]


# -- view_node -------------------------------------------------------------------
VIEW_PARAMETERS = [
    # ASSUMPTION: the loopback only, as the launcher's discovery: a viewer elsewhere needs
    # host 0.0.0.0, which opens the graph's data to the network (ddarm_sim/runs/README.md, Security)
    Param("host", "127.0.0.1", "the address the Foxglove WebSocket server listens on", read_only=True),
    Param("port", 8765, "its port (Foxglove's default)", "", 1, 65535, read_only=True),
    # ASSUMPTION: 50 Hz of simulated time is smooth for a browser's plots and 3-D panel,
    # and 20 times fewer messages than the plant's 1 kHz
    Param(
        "rate_hz",
        50.0,
        "a stamped topic (the per-tick ones, /tf, /clock) is forwarded at most this often, by its stamps",
        "Hz",
        0.1,
        20000.0,
        read_only=True,
    ),
    Param("discovery_period_s", 1.0, "look for new topics this often", "s", 0.05, 60.0, read_only=True),
]


# -- container_node ------------------------------------------------------------
#: the nodes a container can run, in the order they are built (the recorder first, so
#: its subscriptions exist before anything is published; the plant last, as the
#: launcher starts it)
CONTAINER_NODES = ("recorder", "trajectory", "state_publisher", "feedforward", "servos", "controller_i", "plant")


# -- container_node ------------------------------------------------------------
CONTAINER_PARAMETERS = [
    Param(
        "nodes",
        ["recorder", "trajectory", "state_publisher", "feedforward", "servos", "plant"],
        "the nodes to run in this process, from: " + ", ".join(CONTAINER_NODES) + " (controller_i: controller_1, "
        "controller_2, ...); each reads its parameters under its own name",
        read_only=True,
    ),
]


# -- the plant's parameters as its objects ----------------------------------------------
def plant_config(p: dict, period_s: float) -> PlantConfig:
    """The ``PlantConfig`` of the plant node's parameter values ``p`` (a bad one: a
    ``StartupError`` naming it)."""
    return config_from(PlantConfig, p, control_period_s=period_s)


#: parameters that act while the node runs (the others are read-only): name -> Timing field
LIVE_TIMING = {
    "resend_timeout_s": "resend_s",
    "fault_timeout_s": "fault_s",
    "startup_timeout_s": "startup_s",
    "command_max_age_s": "command_max_age_s",
    "recorder_timeout_s": "recorder_s",
}


def plant_timing(p: dict) -> Timing:
    """The drivers' wall-clock limits of the plant node's parameter values ``p``."""
    return Timing(
        p["resend_timeout_s"],
        p["fault_timeout_s"],
        p["startup_timeout_s"],
        p["command_max_age_s"],
        p["recorder_timeout_s"],
    )


def plant_disturbance(p: dict, clock: TickClock) -> tuple[int, Disturbance] | None:
    """The plant node's disturbance and its first tick, if its parameters give one."""
    if p["disturbance_start_s"] is None:
        return None
    return (
        clock.ticks_in(p["disturbance_start_s"]),
        Disturbance(
            p["disturbance_frame"],
            tuple(p["disturbance_point"]),
            tuple(p["disturbance_force"]),
            tuple(p["disturbance_torque"]),
        ),
    )
