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
  /ddarm/plant/status        diagnostic_msgs/DiagnosticArray   faults, refused input, "graph
                                                       ready", progress, the closing line
                                                       (latched: transient local)
Parameters: PLANT_PARAMETERS (ddarm_sim/graph/node_parameters.py; bad updates refused).

The rules of time (start-up, lockstep, re-sends, faults, realtime) are the pure drivers of
ddarm_sim.stepping (driver.py states them); this node hands them the wall-clock time and what
arrived, and carries out what they return. An exception in the physics ends the run (ERROR, 1).
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from ddarm_control.graph import announce
from ddarm_control.graph.intra_process import GraphNode
from ddarm_control.graph.parameters import StartupError, declare_parameters
from ddarm_control.graph.run import FatalError, run_node
from ddarm_control.graph.status import StatusReporter
from ddarm_control.graph.topics import (
    CLOCK,
    DISTURBANCE,
    DRIVE_STATE,
    GROUND_TRUTH,
    JOINT_STATES,
    RECORDER_PROGRESS,
    clock_qos,
    command_topic,
    event_qos,
    latched_qos,
    progress_qos,
    status_topic,
    tick_qos,
)
from ddarm_control.ticks import TickClock
from ddarm_description.indirect_drive import select_arm
from ddarm_description.params import load_arm_params
from ddarm_msgs.msg import ArmState, DriveState, JointCommand
from ddarm_msgs.msg import Disturbance as DisturbanceMsg
from ddarm_sim.graph.node_parameters import LIVE_TIMING, plant_config, plant_disturbance, plant_timing
from ddarm_sim.graph.node_parameters import PLANT_PARAMETERS as PARAMETERS
from ddarm_sim.nodes import conversions as conv
from ddarm_sim.plant.plant import Measurement, Plant
from ddarm_sim.stepping.driver import (
    Fault,
    Finished,
    GraphReady,
    Publish,
    Readiness,
    RecorderLost,
    Resend,
    StartupFailed,
)
from ddarm_sim.stepping.lockstep import LockstepDriver, Offer
from ddarm_sim.stepping.realtime import RealtimeDriver, histogram_bin, histogram_percentile_ms

#: while tick 0 waits, say what for this often (s, wall)
WAIT_LOG_PERIOD_S = 5.0
#: a watchdog wake this much later than the previous one (period resend_timeout_s / 2): the
#: plant did not run (descheduled, or ~1 s blocked in a DDS write to a SIGKILLed subscriber);
#: that time is excused, not the servos' silence, and the wake decides nothing
STALL_S = 0.2
#: after the last tick, the longest the plant waits for the servos' last answers (s, wall;
#: realtime: always this long) and, with flow control, for the recorder's last tick
FINISH_GRACE_S = 0.5


class PlantNode(GraphNode):
    """Thin adapter: parameters -> PlantConfig and a driver; ROS messages -> the driver's
    inputs; the driver's actions -> ROS messages."""

    def __init__(self) -> None:
        super().__init__("plant")
        p = declare_parameters(self, PARAMETERS, on_update=self._on_parameters)
        self.p = p
        self.arm = select_arm(p["arm"], load_arm_params())
        self.names = list(self.arm.joint_names)
        self.clock = TickClock.from_rate(p["control_rate_hz"])
        q0 = np.array(p["initial_position"], dtype=float)
        if q0.shape != (6,):
            raise StartupError(f"parameter initial_position: needs 6 values, got {len(q0)}")
        config = plant_config(p, self.clock.period_s)
        self.plant = Plant(self.arm, config, q0)
        self.timing = plant_timing(p)
        disturbance = plant_disturbance(p, self.clock)
        self.created_at = time.monotonic()
        self.waiting_logged_at = self.created_at
        self.last_watchdog = self.created_at
        self.external = tuple(p["external_joints"])
        kw = dict(
            n_ticks=self.clock.ticks_in(p["duration_s"]) if p["duration_s"] > 0 else None,
            min_subscribers=p["min_subscribers"],
            disturbance=disturbance,
            created_at=self.created_at,
        )
        self.realtime = p["mode"] == "realtime"
        window = p["recorder_window_ticks"] or None
        self.driver = (
            RealtimeDriver(self.plant, self.timing, **kw)
            if self.realtime
            else LockstepDriver(self.plant, self.timing, recorder_window=window, **kw)
        )
        self.status = StatusReporter(self, "plant")
        qos = tick_qos(p["qos"])
        self.pub_js = self.create_publisher(JointState, JOINT_STATES, qos)
        self.pub_truth = self.create_publisher(ArmState, GROUND_TRUTH, qos)
        self.pub_drive = self.create_publisher(DriveState, DRIVE_STATE, qos)
        self.pub_clock = self.create_publisher(Clock, CLOCK, clock_qos())
        self.messages = conv.TickMessages(self.names, self.clock.period_ns)  # CDR bytes (messages/cdr.py)
        for i, name in enumerate(self.names):
            take = conv.command_callback(i, name, command_topic(name), self.on_command, self._refuse)
            self.create_tick_subscription(JointCommand, command_topic(name), take, qos, when_asked=self.realtime)
        self.create_subscription(DisturbanceMsg, DISTURBANCE, self.on_disturbance, event_qos())
        self.last_js: bytes | None = None  # with last_clock: re-sent when commands are late
        self.exit_code = 0
        self.stop_requested = False
        # wall time between advances, as a histogram (10 us bins to 100 ms): constant memory
        self.tick_gap_counts = np.zeros(10_001, dtype=np.int64)
        self.last_advance: float | None = None
        self.progress_ticks = self.clock.ticks_in(p["progress_period_s"]) if p["progress_period_s"] > 0 else 0
        self.recorder_ready = not p["wait_for_recorder"]
        if p["wait_for_recorder"]:
            self.create_subscription(DiagnosticArray, status_topic("recorder"), self.on_recorder_status, latched_qos())
        if window is not None and not self.realtime:
            self.create_subscription(Clock, RECORDER_PROGRESS, self.on_recorder_progress, progress_qos())
        d, t, ready = self.driver, self.created_at, self._readiness
        self._carry_out(d.on_period(t, ready) if isinstance(d, RealtimeDriver) else d.on_timer(t, ready))
        if self.realtime:
            self.create_timer(self.clock.period_s, self.realtime_tick)
        else:
            self.watchdog_timer = self.create_timer(p["resend_timeout_s"] / 2, self.watchdog)
        self.get_logger().info(
            f"plant ready: {p['mode']}, {p['control_rate_hz']:g} Hz, {config.scheme} x{config.substeps}, "
            f"duration {p['duration_s']:g} s"
        )
        self.crowded: set[str] = set()  # command topics with more than one publisher
        self.create_timer(1.0, self.check_publishers)
        for joint in self.external:
            self.get_logger().info(
                f"{joint} is commanded from outside the launch: {announce.HOLDING} until its "
                f"controller answers /joint_states on {command_topic(joint)}"
            )

    def _on_parameters(self, name: str, value) -> None:
        """A live parameter took a new value (bounds were checked by declare_parameters)."""
        setattr(self.timing, LIVE_TIMING[name], float(value))
        if name == "resend_timeout_s" and hasattr(self, "watchdog_timer"):
            self.destroy_timer(self.watchdog_timer)
            self.watchdog_timer = self.create_timer(float(value) / 2, self.watchdog)

    def _waiting_for(self, silent: tuple[int, ...]) -> str:
        """What tick 0 is held for, in words (start-up messages)."""
        return announce.holding_reason(
            [self.names[i] for i in silent],
            self.external,
            self.pub_js.get_subscription_count(),
            self.p["min_subscribers"],
            self.recorder_ready,
            command_topic,
        )

    def _readiness(self) -> Readiness:
        return Readiness(self.pub_js.get_subscription_count(), self.recorder_ready)

    # -- the driver's actions -----------------------------------------------------------
    def _carry_out(self, actions: list) -> None:
        for action in actions:
            if isinstance(action, Publish):
                self._publish(action.measurement)
            elif isinstance(action, Resend):
                self.pub_js.publish(self.last_js)  # best effort may have dropped it, or the
                self.pub_clock.publish(self.last_clock)  # /clock a trajectory window waits for
            elif isinstance(action, Fault):
                self._report_fault(action)
            elif isinstance(action, GraphReady):
                self.status.announce(f"{announce.GRAPH_READY}: running from tick 0")
            elif isinstance(action, Finished):
                self._finish(action.tick)
            elif isinstance(action, RecorderLost):
                self.status.report(
                    StatusReporter.ERROR,
                    f"the recorder has written nothing past tick {action.recorded} for "
                    f"{action.waited_s:.1f} s while tick {action.tick + 1} waited for it: going "
                    "on without flow control (the bag may miss ticks)",
                )
            elif isinstance(action, StartupFailed):
                self.status.announce(
                    f"{announce.CANNOT_START} after {action.waited_s:.0f} s: "
                    f"{self._waiting_for(action.silent)}; giving up",
                    StatusReporter.ERROR,
                )
                self.exit_code = 1
                self.stop_requested = True

    def _publish(self, m: Measurement) -> None:
        # /joint_states first: it is on the lockstep's critical path (the servos wait
        # for it); the rest goes out while they compute.
        self.last_js = self.messages.joint_state(m)
        self.pub_js.publish(self.last_js)
        self.last_clock = self.messages.clock(m)
        self.pub_clock.publish(self.last_clock)
        if self.p["publish_ground_truth"]:
            self.pub_truth.publish(self.messages.ground_truth(m))
            self.pub_drive.publish(self.messages.drive_state(m))
        if self.driver.graph_ready and m.tick > 0:
            now = time.perf_counter()
            if self.last_advance is not None:
                self.tick_gap_counts[histogram_bin(now - self.last_advance)] += 1
            self.last_advance = now
            if self.progress_ticks and m.tick % self.progress_ticks == 0:
                self.status.announce(announce.progress_line(m.time_s), time_s=f"{m.time_s:.3f}")

    def _report_fault(self, fault: Fault) -> None:
        names = [self.names[i] for i in fault.joints]
        self.status.count("faults", len(names))
        self.status.report(
            StatusReporter.ERROR,
            f"no command from {', '.join(names)} for tick {fault.tick} "
            f"within {fault.after_s:g} s: applying u = 0 (back-EMF braking only)",
            stamp=conv.stamp(fault.tick, self.clock.period_ns),
            faulted=",".join(names),
        )

    def _refuse(self, kind: str, text: str) -> None:
        self.status.refuse(kind, text, subject="command", stamp=conv.stamp(self.plant.state.tick, self.clock.period_ns))

    def _stepping(self, call, *args):
        """A driver call that may step the plant: an exception in the physics ends the run."""
        try:
            return call(*args)
        except Exception as exc:
            self.status.report(
                StatusReporter.ERROR, f"the plant failed at tick {self.plant.state.tick}: {exc!r}; stopping the run"
            )
            self.exit_code = 1
            self.stop_requested = True
            raise FatalError(f"plant step failed at tick {self.plant.state.tick}") from exc

    # -- input -------------------------------------------------------------------------
    def on_command(
        self, index: int, joint_name: str, stamp_ns: int, tick: int, voltage: float, received_ns: int | None = None
    ) -> None:
        (driver := self.driver).hear(index)
        if not driver.graph_ready:
            return
        name = self.names[index]
        if joint_name != name:
            self._refuse("wrong_joint", f"command on {command_topic(name)} names {joint_name!r}")
            return
        now = time.monotonic()
        if isinstance(driver, RealtimeDriver):  # taken at the period: it came when DDS received it
            now -= max(0.0, (time.time_ns() - received_ns) * 1e-9) if received_ns else 0.0
            if not driver.on_command(now, index, voltage):
                self._refuse("not_finite", f"{name}: voltage {voltage}")
            return
        if self.clock.exact(stamp_ns) != tick:
            self._refuse("bad_stamp", f"{name}: stamp {stamp_ns} ns is not tick {tick}'s time")
            return
        outcome, actions = self._stepping(driver.on_command, now, index, tick, voltage)
        if outcome is not Offer.ACCEPTED:
            if outcome in (Offer.NOT_FINITE, Offer.FUTURE):
                self._refuse(outcome.value, f"{name}: tick {tick} (current {driver.barrier.tick}), voltage {voltage}")
            elif outcome in (Offer.STALE, Offer.DUPLICATE):
                self.status.count(outcome.value)
        if actions:
            self._carry_out(actions)

    def on_disturbance(self, msg: DisturbanceMsg) -> None:
        try:
            dist = conv.disturbance_from_msg(msg)
            if dist.frame:
                self.plant.dynamics.point_jacobian(dist.frame, np.zeros(3), self.plant.state.q)
        except (ValueError, KeyError) as exc:
            self._refuse("disturbance", str(exc))
            return
        self.plant.set_disturbance(dist)
        self.status.report(
            StatusReporter.OK,
            f"disturbance set: frame {dist.frame!r}, force {dist.force_n} N, torque {dist.joint_torque_nm} N m",
        )

    def on_recorder_progress(self, msg: Clock) -> None:
        driver = self.driver
        assert isinstance(driver, LockstepDriver)  # subscribed in lockstep only
        tick, forged = self.clock.at_or_before(conv.stamp_to_ns(msg.clock)), driver.forged_progress
        self._carry_out(self._stepping(driver.on_recorded, time.monotonic(), tick))
        if driver.forged_progress > forged:  # no recorder has written a tick not yet published
            self.status.refuse("progress", f"tick {tick} is ahead of the plant's {driver.barrier.tick}")

    def on_recorder_status(self, msg) -> None:
        if announce.says_recording(msg):
            self.recorder_ready = True

    # -- time --------------------------------------------------------------------------
    def watchdog(self) -> None:
        now, driver = time.monotonic(), self.driver
        assert isinstance(driver, LockstepDriver)  # its timer runs in lockstep only
        gap, self.last_watchdog = now - self.last_watchdog, now
        if gap > STALL_S and driver.graph_ready:
            driver.excuse(gap)
            return
        self._carry_out(self._stepping(driver.on_timer, now, self._readiness))
        self._say_what_holds_tick_0(now)

    def _say_what_holds_tick_0(self, now: float) -> None:
        """While tick 0 waits, say every WAIT_LOG_PERIOD_S what for (a user starting an
        external controller sees what is missing)."""
        if (
            self.driver.finished
            or getattr(self.driver, "started", True)
            or now - self.waiting_logged_at < WAIT_LOG_PERIOD_S
        ):
            return
        self.waiting_logged_at = now
        self.get_logger().info(
            f"{announce.HOLDING} ({now - self.created_at:.0f} s of "
            f"{self.timing.startup_s:g} s): {self._waiting_for(self.driver.silent)}"
        )

    def check_publishers(self) -> None:
        """A joint's commands come from one controller: a second publisher on its topic
        is named (its commands for a tick already taken are not applied: duplicates)."""
        for name in self.names:
            topic = command_topic(name)
            n = self.count_publishers(topic)
            if n > 1 and topic not in self.crowded:
                self.crowded.add(topic)
                rule = (
                    "the latest command is applied, whoever sent it"
                    if self.realtime
                    else "only the first command of each tick is applied, the others are refused as duplicates"
                )
                self.status.report(StatusReporter.WARN, f"{n} publishers on {topic}: {rule}")
            elif n <= 1:
                self.crowded.discard(topic)

    def realtime_tick(self) -> None:
        driver = self.driver
        assert isinstance(driver, RealtimeDriver)  # its timer runs on the wall clock only
        self.take_pending()  # the commands DDS has received since the last period
        self._carry_out(self._stepping(driver.on_period, time.monotonic(), self._readiness))

    def _finish(self, tick: int) -> None:
        d = self.driver
        realtime: dict[str, Any] = (
            {"faulted_ticks": d.faulted_ticks, **d.freshness.figures()} if isinstance(d, RealtimeDriver) else {}
        )
        summary = announce.PlantSummary(
            tick=tick,
            time_s=self.clock.seconds(tick),
            resends=getattr(self.driver, "resends", 0),
            holds=getattr(self.driver, "holds", 0),
            stalls=getattr(self.driver, "stalls", 0),
            p50_ms=self._gap_percentile(50),
            p99_ms=self._gap_percentile(99),
            cpu_s=time.process_time(),
            **realtime,
        )
        self.status.announce(summary.text(), **summary.values())
        # stop once the servos have answered the last tick (lockstep: their commands are
        # out, so the recorder gets them); realtime, or a joint that never answers: after
        # FINISH_GRACE_S
        self.finished_at = time.monotonic()
        self.create_timer(0.005, self._stop_when_answered)

    def _stop_when_answered(self) -> None:
        waited = time.monotonic() - self.finished_at
        if self.driver.recorder_has_all or waited >= self.timing.recorder_s:  # a lagging recorder: wait
            if self.driver.last_tick_answered or waited >= FINISH_GRACE_S:
                self.stop_requested = True

    def _gap_percentile(self, q: float) -> float:
        """Percentile (ms) of the wall time between ticks."""
        return histogram_percentile_ms(self.tick_gap_counts, q)


def main(args=None) -> int:
    return run_node(PlantNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
