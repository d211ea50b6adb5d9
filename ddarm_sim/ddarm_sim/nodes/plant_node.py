"""The plant node: the simulated arm on the ROS graph (a thin adapter over Plant).

Subscribes:
  /ddarm/joint_<i>/command   ddarm_msgs/JointCommand   amplifier input u (V) for a tick
  /ddarm/disturbance         ddarm_msgs/Disturbance    external force / joint torques
Publishes (every tick, stamped with simulated time t_k = k / control_rate_hz):
  /joint_states              sensor_msgs/JointState    encoder position, velocity-circuit
                                                       velocity, effort = motor torque
  /ddarm/ground_truth        ddarm_msgs/ArmState       true q, qd, qdd, torque
  /ddarm/drive_state         ddarm_msgs/DriveState     u, torque, current, EMF, flags
  /clock                     rosgraph_msgs/Clock       the plant owns simulated time
  /ddarm/plant/status        diagnostic_msgs/DiagnosticArray   faults, refused input
Parameters: see PARAMETERS below (type, unit, bounds; bad updates refused).

Lockstep (default): the state for t_k is published; the plant integrates one period
only when all six commands stamped k have arrived (LockstepBarrier). Missing
commands: the state is re-sent after ``resend_timeout_s``; after ``fault_timeout_s``
the missing joints get u = 0 (back-EMF braking only, eq. 8), the fault is reported,
and the run goes on. Real-time: a wall-clock timer advances with each joint's latest
command, faulting commands older than ``command_max_age_s``.
"""
from __future__ import annotations

import sys
import time

import numpy as np
import rclpy
from ddarm_msgs.msg import ArmState, Disturbance as DisturbanceMsg, DriveState, JointCommand
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from ddarm_control.nodes.common import (CLOCK, DISTURBANCE, DRIVE_STATE, GROUND_TRUTH,
                                        JOINT_STATES, Param, StatusReporter, clock_qos,
                                        command_topic, declare_parameters, event_qos,
                                        run_node, tick_qos)
from ddarm_description.indirect_drive import ARMS, select_arm
from ddarm_description.params import load_arm_params

from ..lockstep import LockstepBarrier, Offer
from ..plant import Measurement, Plant, PlantConfig
from . import conversions as conv

PARAMETERS = [
    Param("arm", "direct_drive", "the arm: the data file's direct drive, or section 4's geared "
          "comparison arm", choices=ARMS, read_only=True),
    Param("control_rate_hz", 1000.0, "control (tick) rate", "Hz", 10.0, 20000.0, read_only=True),
    Param("mode", "lockstep", "lockstep: advance when all commands arrived; realtime: wall clock",
          choices=("lockstep", "realtime"), read_only=True),
    Param("substeps", 1, "integration steps per control period", "", 1, 64, read_only=True),
    Param("scheme", "rk4", "integration scheme", choices=("rk4", "semi_implicit_euler"), read_only=True),
    Param("initial_position", [0.0] * 6, "initial joint angles", "rad", read_only=True),
    Param("payload_kg", 0.0, "point mass at the tip (section 2: at most 6 kg)", "kg", 0.0, 6.0,
          read_only=True),
    Param("gravity", True, "gravity on", read_only=True),
    Param("friction", True, "Coulomb and viscous friction on", read_only=True),
    Param("locked_joints", "", "comma-separated joints held still (3.4 single-link tests)",
          read_only=True),
    Param("seed", -1, "noise seed (-1: no noise)", "", -1, 2 ** 31 - 1, read_only=True),
    Param("velocity_noise_sd", [0.0] * 6, "velocity measurement noise sd", "rad/s", read_only=True),
    Param("torque_noise_sd", [0.0] * 6, "torque disturbance noise sd, per tick", "N m", read_only=True),
    Param("duration_s", 0.0, "simulated time after which the plant stops (0: never)", "s",
          0.0, 1.0e7, read_only=True),
    Param("resend_timeout_s", 0.01, "re-send the state when commands are missing this long", "s",
          0.001, 10.0),
    Param("fault_timeout_s", 1.0, "declare missing commands a fault after this long", "s", 0.01, 60.0),
    Param("startup_timeout_s", 60.0, "wait this long for the first complete tick", "s", 0.1, 600.0),
    Param("command_max_age_s", 0.01, "realtime mode: a command older than this is a fault", "s",
          0.0001, 10.0),
    Param("qos", "best_effort", "reliability of per-tick topics", choices=("best_effort", "reliable"),
          read_only=True),
    Param("publish_ground_truth", True, "publish /ddarm/ground_truth and /ddarm/drive_state",
          read_only=True),
    Param("min_subscribers", 0, "publish tick 0 only when /joint_states has this many subscribers "
          "(the launcher: the servos process or six servo processes, + the recorder)", "", 0, 1000, read_only=True),
    Param("wait_for_recorder", False, "hold tick 0 (re-sending it) until the recorder reports on "
          "/ddarm/recorder/status that it receives every per-tick topic", read_only=True),
    Param("disturbance_frame", "", "scenario disturbance: model frame of the force", read_only=True),
    Param("disturbance_point", [0.0, 0.0, 0.0], "scenario disturbance: point in that frame", "m",
          read_only=True),
    Param("disturbance_force", [0.0, 0.0, 0.0], "scenario disturbance: force, base axes", "N",
          read_only=True),
    Param("disturbance_torque", [0.0] * 6, "scenario disturbance: joint torques", "N m", read_only=True),
    Param("disturbance_start_s", -1.0, "scenario disturbance: start time (-1: none)", "s", -1.0, 1e7,
          read_only=True),
    Param("progress_period_s", 1.0, "log progress every this much simulated time (0: never)", "s",
          0.0, 1e6, read_only=True),
]

MAX_LOGGED_PER_KIND = 10


class PlantNode(Node):
    """Thin adapter: parameters -> PlantConfig; commands -> LockstepBarrier -> Plant."""

    def __init__(self) -> None:
        super().__init__("plant")
        p = declare_parameters(self, PARAMETERS)
        self.arm = select_arm(p["arm"], load_arm_params())
        self.names = list(self.arm.joint_names)
        self.period_ns = int(round(1e9 / p["control_rate_hz"]))
        seeded = p["seed"] >= 0
        q0 = np.array(p["initial_position"], dtype=float)
        if q0.shape != (6,):
            raise ValueError(f"initial_position needs 6 values, got {len(q0)}")
        config = PlantConfig(
            control_period_s=self.period_ns * 1e-9, substeps=p["substeps"], scheme=p["scheme"],
            payload_kg=p["payload_kg"], gravity=p["gravity"], friction=p["friction"],
            locked_joints=tuple(n.strip() for n in p["locked_joints"].split(",") if n.strip()),
            seed=p["seed"] if seeded else None,
            velocity_noise_sd_rad_s=tuple(p["velocity_noise_sd"]) if seeded else None,
            torque_noise_sd_nm=tuple(p["torque_noise_sd"]) if seeded else None)
        self.plant = Plant(self.arm, config, q0)
        self.p = p
        self.n_ticks = int(round(p["duration_s"] * 1e9 / self.period_ns)) if p["duration_s"] > 0 else None
        self.barrier = LockstepBarrier()
        self.status = StatusReporter(self, "plant")
        qos = tick_qos(p["qos"])
        self.pub_js = self.create_publisher(JointState, JOINT_STATES, qos)
        self.pub_truth = self.create_publisher(ArmState, GROUND_TRUTH, qos)
        self.pub_drive = self.create_publisher(DriveState, DRIVE_STATE, qos)
        self.pub_clock = self.create_publisher(Clock, CLOCK, clock_qos())
        for i, name in enumerate(self.names):
            self.create_subscription(JointCommand, command_topic(name),
                                     lambda msg, i=i: self.on_command(i, msg), qos)
        self.create_subscription(DisturbanceMsg, DISTURBANCE, self.on_disturbance, event_qos())
        self.latest: dict[int, tuple[float, float]] = {}     # realtime: joint -> (u, wall time)
        self.last_js: JointState | None = None       # the latest state, re-sent when commands are late
        self.finished = False
        self.exit_code = 0
        self.resends = 0
        # wall time between advances, as a histogram (10 us bins to 100 ms): constant memory
        self.tick_gap_counts = np.zeros(10_001, dtype=np.int64)
        self.last_advance: float | None = None
        self.started = False
        self.graph_ready = False
        self.scenario_disturbance = None
        if p["disturbance_start_s"] >= 0:
            from ..disturbance import Disturbance
            self.scenario_disturbance = (
                int(round(p["disturbance_start_s"] * 1e9 / self.period_ns)),
                Disturbance(p["disturbance_frame"], tuple(p["disturbance_point"]),
                            tuple(p["disturbance_force"]), tuple(p["disturbance_torque"])))
        self.progress_ticks = (int(round(p["progress_period_s"] * 1e9 / self.period_ns))
                               if p["progress_period_s"] > 0 else 0)
        self.published_at = self.sent_at = self.created_at = time.monotonic()
        self.recorder_ready = not p["wait_for_recorder"]
        if p["wait_for_recorder"]:
            from diagnostic_msgs.msg import DiagnosticArray
            from ddarm_control.nodes.common import latched_qos, status_topic
            self.create_subscription(DiagnosticArray, status_topic("recorder"), self.on_recorder_status,
                                     latched_qos())
        self._check_graph_ready()
        if p["mode"] == "lockstep":
            self.create_timer(p["resend_timeout_s"] / 2, self.watchdog)
        else:
            self.create_timer(self.period_ns * 1e-9, self.realtime_tick)
        self.get_logger().info(
            f"plant ready: {p['mode']}, {p['control_rate_hz']:g} Hz, {config.scheme} x{config.substeps}, "
            f"duration {p['duration_s']:g} s")

    # -- publishing ----------------------------------------------------------------
    def _publish(self, m: Measurement) -> None:
        # /joint_states first: it is on the lockstep's critical path (the servos wait
        # for it); the rest goes out while they compute.
        t = conv.stamp(m.tick, self.period_ns)
        self.last_js = conv.joint_state(m, self.names, t)
        self.pub_js.publish(self.last_js)
        self.published_at = self.sent_at = time.monotonic()
        self.pub_clock.publish(conv.clock(t))
        if self.p["publish_ground_truth"]:
            self.pub_truth.publish(conv.ground_truth(m, self.names, t))
            self.pub_drive.publish(conv.drive_state(m, self.names, t))

    def _refuse(self, kind: str, text: str) -> None:
        n = self.status.count(f"refused_{kind}")
        if n <= MAX_LOGGED_PER_KIND or n % 1000 == 0:
            self.status.report(StatusReporter.WARN, f"refused command ({kind}, #{n}): {text}",
                               stamp=conv.stamp(self.barrier.tick, self.period_ns))

    # -- input -------------------------------------------------------------------------
    def on_command(self, index: int, msg: JointCommand) -> None:
        if self.finished or not self.graph_ready:
            return
        name = self.names[index]
        if msg.joint_name != name:
            self._refuse("wrong_joint", f"command on {command_topic(name)} names {msg.joint_name!r}")
            return
        if self.p["mode"] == "realtime":
            if not np.isfinite(msg.voltage):
                self._refuse("not_finite", f"{name}: voltage {msg.voltage}")
                return
            self.latest[index] = (msg.voltage, time.monotonic())
            return
        if conv.stamp_to_ns(msg.header.stamp) != msg.tick * self.period_ns:
            self._refuse("bad_stamp", f"{name}: stamp {conv.stamp_to_ns(msg.header.stamp)} ns "
                                      f"is not tick {msg.tick}'s time")
            return
        outcome = self.barrier.offer(index, msg.tick, msg.voltage)
        if outcome in (Offer.NOT_FINITE, Offer.FUTURE):
            self._refuse(outcome.value, f"{name}: tick {msg.tick} (current {self.barrier.tick}), "
                                        f"voltage {msg.voltage}")
        elif outcome in (Offer.STALE, Offer.DUPLICATE):
            self.status.count(outcome.value)
        if self.barrier.ready():
            self._advance()

    def on_disturbance(self, msg: DisturbanceMsg) -> None:
        try:
            dist = conv.disturbance_from_msg(msg)
            if dist.frame:
                self.plant.dynamics.point_jacobian(dist.frame, np.zeros(3), self.plant.state.q)
        except (ValueError, KeyError) as exc:
            self._refuse("disturbance", str(exc))
            return
        self.plant.set_disturbance(dist)
        self.status.report(StatusReporter.OK, f"disturbance set: frame {dist.frame!r}, "
                                              f"force {dist.force_n} N, torque {dist.joint_torque_nm} N m")

    # -- time --------------------------------------------------------------------------
    def _advance(self) -> None:
        u, faulted = self.barrier.advance()
        self.started = True
        now = time.perf_counter()
        if self.last_advance is not None:
            self.tick_gap_counts[min(int((now - self.last_advance) * 1e5), 10_000)] += 1
        self.last_advance = now
        self._step(u, faulted)

    def _step(self, u: np.ndarray, faulted: np.ndarray) -> None:
        if self.scenario_disturbance is not None and self.plant.state.tick == self.scenario_disturbance[0]:
            self.plant.set_disturbance(self.scenario_disturbance[1])
        m = self.plant.step(u, faulted=faulted)
        self._publish(m)
        if self.progress_ticks and m.tick % self.progress_ticks == 0:
            self.get_logger().info(f"progress: t = {m.time_s:.3f} s simulated")
        if self.n_ticks is not None and m.tick >= self.n_ticks:
            self._finish()

    def _finish(self) -> None:
        self.finished = True
        self.status.report(StatusReporter.OK,
                           f"finished at tick {self.plant.state.tick} "
                           f"({self.plant.state.tick * self.period_ns * 1e-9:g} s simulated), "
                           f"{self.resends} re-sends, tick wall p50 {self._gap_percentile(50):.3f} ms "
                           f"p99 {self._gap_percentile(99):.3f} ms, cpu {time.process_time():.2f} s",
                           resends=self.resends)
        # let subscribers (the recorder) take the last messages, then stop
        self.create_timer(0.5, lambda: rclpy.try_shutdown())

    def _gap_percentile(self, q: float) -> float:
        """Percentile (ms) of the wall time between ticks, from the 10 us histogram."""
        total = self.tick_gap_counts.sum()
        if total == 0:
            return float("nan")
        k = int(np.searchsorted(np.cumsum(self.tick_gap_counts), q / 100.0 * total))
        return (k + 0.5) * 0.01

    def on_recorder_status(self, msg) -> None:
        if any(st.message.startswith("recording") for st in msg.status):
            self.recorder_ready = True

    def _check_graph_ready(self) -> None:
        """Tick 0 counts once the servos are subscribed and the recorder receives every
        per-tick topic; until then tick 0 is re-sent (nothing of the run is missed)."""
        if self.graph_ready:
            return
        waited = time.monotonic() - self.created_at
        if waited > self.p["startup_timeout_s"]:
            self.status.report(StatusReporter.ERROR, f"the graph is not ready after {waited:.0f} s "
                               f"(subscribers of /joint_states: {self.pub_js.get_subscription_count()}, "
                               f"recorder ready: {self.recorder_ready}): giving up")
            self.exit_code = 1
            self.finished = True
            rclpy.try_shutdown()
            return
        if self.pub_js.get_subscription_count() < self.p["min_subscribers"]:
            return
        if time.monotonic() - self.sent_at > self.p["resend_timeout_s"] or self.last_js is None:
            self._publish(self.plant.measure())        # tick 0, all topics, until the recorder has them
        if self.recorder_ready:
            self.graph_ready = True
            self.published_at = self.sent_at = time.monotonic()
            self.get_logger().info("graph ready: running from tick 0")

    def _running(self) -> bool:
        """False once finished, or while the graph is not ready (then: check it)."""
        if not self.finished and not self.graph_ready:
            self._check_graph_ready()
            return False
        return not self.finished

    def watchdog(self) -> None:
        if not self._running():
            return
        now = time.monotonic()
        fault_after = self.p["fault_timeout_s"] if self.started else self.p["startup_timeout_s"]
        if now - self.published_at > fault_after:
            new = self.barrier.declare_fault()
            names = [self.names[i] for i in np.flatnonzero(new)]
            self.status.count("faults", len(names))
            self.status.report(StatusReporter.ERROR,
                               f"no command from {', '.join(names)} for tick {self.barrier.tick} "
                               f"within {fault_after:g} s: applying u = 0 (back-EMF braking only)",
                               stamp=conv.stamp(self.barrier.tick, self.period_ns),
                               faulted=",".join(names))
            if self.barrier.ready():
                self._advance()
        elif now - self.sent_at > self.p["resend_timeout_s"]:
            self.resends += 1          # best-effort QoS may have dropped the state
            self.sent_at = now
            self.pub_js.publish(self.last_js)

    def realtime_tick(self) -> None:
        if not self._running():
            return
        now = time.monotonic()
        u = np.zeros(6)
        faulted = np.ones(6, bool)
        for i, (volts, at) in self.latest.items():
            if now - at <= self.p["command_max_age_s"]:
                u[i], faulted[i] = volts, False
        if faulted.any() and self.started:
            self.status.count("faulted_ticks")
        self.started = self.started or not faulted.any()
        self._step(u, faulted)


def main(args=None) -> int:
    return run_node(PlantNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
