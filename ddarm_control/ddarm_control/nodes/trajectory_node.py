"""The trajectory node: publishes the scenario's reference in windows; takes user trajectories.

Publishes:  /ddarm/reference        ddarm_msgs/SampledTrajectory (latched), sampled at
            the plant's ticks, one window at a time (``trajectory.WindowSchedule``):
            window w, ticks w * window_ticks .. (w + 1.25) * window_ticks - 1 of the
            reference (WINDOW_OVERLAP), is sent when /clock reaches its first tick; ``end_tick``
            says where the reference ends. No process holds a run's whole reference.
            /ddarm/trajectory/status diagnostic_msgs/DiagnosticArray
Subscribes: /ddarm/joint_trajectory trajectory_msgs/JointTrajectory: validated by
            ddarm_control.trajectories.validation (bad ones are refused with the reasons, logged
            and on the status topic; the node keeps running); a good one becomes a
            new reference starting ``lead_ticks`` after the current tick.
            /clock                  rosgraph_msgs/Clock: the current tick, its latest message
                                    taken every ``clock_poll_period_s`` of wall time (not each
                                    of its 1000 a simulated second; in a container, each: there
                                    it costs no wake-up) and its stamp read from the bytes;
                                    it sends the windows as they fall due (in lockstep a late
                                    window makes the servos wait, never changes a bit); an
                                    unstamped trajectory starts from it
Parameters: scenario (path of the scenario YAML whose reference to publish).
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from rclpy.timer import Timer
from rosgraph_msgs.msg import Clock
from trajectory_msgs.msg import JointTrajectory

from ddarm_control.graph.node_parameters import TRAJECTORY_PARAMETERS as PARAMETERS
from ddarm_description.indirect_drive import select_arm
from ddarm_description.params import load_arm_params

from ..controller import ControllerSpec, servo_config
from ..feedforward import Feedforward
from ..graph import conversions as conv
from ..graph.intra_process import GraphNode
from ..graph.parameters import declare_parameters
from ..graph.run import release_memory, run_node
from ..graph.status import StatusReporter
from ..graph.topics import CLOCK, REFERENCE, USER_TRAJECTORY, clock_qos, event_qos, latched_qos
from ..ticks import TickClock, cdr_stamp_ns
from ..trajectories.reference import (
    Reference,
    Sampled,
    WindowSchedule,
    load_reference_spec,
    window_overlap,
)
from ..trajectories.tolerances import default_goal_tolerance
from ..trajectories.validation import check_reference, oversized_trajectory, validate_points
from ..trajectories.waypoints import departure, fence, joined, resumed, warm_up


@dataclass
class Source:
    """The reference being published: sampled on demand (``sample(start_tick,
    num_samples)``, a window), and its schedule (which holds its first and last tick)."""

    reference_id: int
    sample: Callable[[int, int], Sampled]
    schedule: WindowSchedule
    sent: Sampled | None = None  # the last window published (``window``)

    def window(self, start_tick: int, num_samples: int) -> Sampled:
        """A window to publish (kept: ``at`` reads the ticks it covers from it)."""
        self.sent = self.sample(start_tick, num_samples)
        return self.sent

    def at(self, tick: int) -> Sampled:
        """The reference at ``tick`` alone (before its first tick its first sample, after
        its last tick its last, where the arm holds): the published window's row when it
        covers the tick (what the servos track; sampling one tick anew cost ~0.2 ms, the
        controller state's every 20 ticks), else sampled."""
        tick = min(max(tick, self.schedule.first), self.schedule.end)
        sent = self.sent
        if sent is not None and 0 <= tick - sent.start_tick < sent.num_samples:
            return sent.window(tick, 1)
        return self.sample(tick, 1)


class Accepted(NamedTuple):
    """A trajectory taken as the reference ``reference_id``: it departs at ``start_tick``
    and ends at ``end_tick``, where its last point holds."""

    reference_id: int
    start_tick: int
    end_tick: int


class TrajectoryNode(GraphNode):
    def __init__(self) -> None:
        super().__init__("trajectory")
        p = declare_parameters(self, PARAMETERS)
        self.p = p
        self.arm = select_arm(p["arm"], load_arm_params())
        self.names = list(self.arm.joint_names)
        self.status = StatusReporter(self, "trajectory")
        self.clock = TickClock.from_rate(p["control_rate_hz"])
        self.period_s = self.clock.period_s
        self.tick = 0
        self.reference_id = 0
        self.pub = self.create_publisher(conv.SampledTrajectory, REFERENCE, latched_qos())
        # raw: the size is checked before rclpy builds a Python object per point (polled:
        # the EventsExecutor takes no raw message)
        self.create_polled_subscription(
            JointTrajectory,
            USER_TRAJECTORY,
            self.on_user_trajectory_bytes,
            event_qos(),
            p["clock_poll_period_s"],
            raw=True,
        )
        self.pending: list[JointTrajectory] = []
        self.fallback: Timer | None = None  # a timer while a trajectory waits for /clock
        self.feedforward = Feedforward(self.arm, "full")  # the torques a reference needs
        warm_up()  # a user's first trajectory then takes no longer than the next
        self.accepting = False  # a /clock taken by _check_joined_in_time moves the tick only
        self.action = None
        if p["controller_name"]:
            from .trajectory_action import TrajectoryAction

            servos = [servo_config(self.arm, ControllerSpec(), j, np.zeros(6)) for j in self.names]
            tolerance = default_goal_tolerance(
                self.arm.coulomb_friction, [c.kstar for c in servos], [c.kp for c in servos], self.arm.encoder_step
            )
            self.action = TrajectoryAction(
                self,
                p["controller_name"],
                p["goal_time_s"],
                p["stopped_velocity_tolerance"],
                tolerance,
                p["feedback_period_s"],
                p["clock_poll_period_s"],
                p["controller_state_period_s"],
            )
        if p["scenario"]:
            spec = load_reference_spec(p["scenario"])
            reference, last = spec.reference_object(self.arm), spec.num_ticks
        else:
            reference = Reference(tuple(float(x) for x in p["initial_position"]))
            last = self.clock.ticks_in(p["hold_s"])
        self.source: Source | None = None
        self.start(0, last, lambda a, n: dataclasses.replace(reference.sample(n, self.period_s, a), end_tick=last))
        # /clock polled (each window goes out on the first poll at or past its first tick;
        # after the trajectories' poll, so a trajectory taken waits for the tick polled next):
        # taking its every message cost this node more CPU than the servos
        self.clock_subscription = self.create_polled_subscription(
            Clock, CLOCK, self.on_clock_bytes, clock_qos(), p["clock_poll_period_s"], raw=True
        )
        self.get_logger().info(
            f"trajectory ready: reference of {last + 1} samples, in windows of {p['window_ticks']} ticks"
        )

    @property
    def current(self) -> Source:
        """The reference going out (``start`` sets the first as the node starts)."""
        assert self.source is not None
        return self.source

    def start(self, first: int, end: int, sample: Callable[[int, int], Sampled]) -> None:
        """A new reference, ticks first..end: its first window goes out now."""
        self.reference_id += 1
        self.source = Source(
            self.reference_id,
            sample,
            WindowSchedule(first, end, self.p["window_ticks"], window_overlap(self.p["window_ticks"])),
        )
        self.send_due()

    def send_due(self) -> None:
        src = self.current
        for a, n in src.schedule.due(self.tick):
            self.pub.publish(conv.sampled_to_msg(src.window(a, n), self.names, src.reference_id))
            release_memory()

    def on_clock_bytes(self, data: bytes, info: dict | None = None) -> None:
        """The current tick: the windows due, then the trajectories that waited for it."""
        ns = cdr_stamp_ns(data)
        if ns is None:
            self.status.refuse("clock", f"a /clock message of {len(data)} bytes holds no valid time")
            return
        self.tick = self.clock.at_or_before(ns)
        if self.accepting:
            return
        self.send_due()
        if self.pending:
            self._take_pending()

    def _take_pending(self) -> None:
        """Accept the trajectories that waited for the current tick."""
        if self.fallback is not None:
            self.destroy_timer(self.fallback)
            self.fallback = None
        pending, self.pending = self.pending, []
        for traj in pending:
            self.accept(traj)

    def on_user_trajectory_bytes(self, data: bytes, info: dict | None = None) -> None:
        reason = oversized_trajectory(len(data))
        if reason:
            self._refuse([reason])
            return
        from rclpy.serialization import deserialize_message

        try:
            msg = deserialize_message(data, JointTrajectory)
        except Exception as exc:  # rclpy raises its RMW error for bytes that are not CDR of the type
            # counted; reported the first times, then every 1000th (a flood must not flood the log)
            self.status.refuse(
                "trajectory", f"{len(data)} bytes that are not a trajectory_msgs/JointTrajectory ({exc})"
            )
            return
        self.on_user_trajectory(msg)

    def on_user_trajectory(self, msg: JointTrajectory) -> None:
        if msg.header.stamp.sec or msg.header.stamp.nanosec:  # stamped: that is "now"
            self.tick = self.clock.ticks_in(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)  # the nearest
            self.accept(msg)
            return
        self.pending.append(msg)  # taken at the next /clock (without one: after 0.5 s)
        if self.fallback is None:
            self.fallback = self.create_timer(0.5, self._no_clock_fallback)

    def _no_clock_fallback(self) -> None:
        """Without a running plant (no /clock), take the trajectory from the last tick known."""
        self._take_pending()

    def accept(self, msg: JointTrajectory, source: str = "trajectory") -> Accepted | list[str]:
        """A user's trajectory as the reference from ``lead_ticks`` after the current tick.

        The arm must never join it part-way: first a fence goes out (the current
        reference from now to the start tick only, saying it goes on), so a servo that
        reaches the start tick before the new reference has arrived waits there (in
        lockstep) instead of running on. The new reference then begins now with the same
        samples as the current one up to the start tick (a servo that takes it early sees
        no jump) and departs from it at the start tick. Refused after the fence, the
        current reference goes out again from now on. Returns what was accepted, or the
        reasons of the refusal (said on the status, as from ``source``)."""
        names, times, points = conv.joint_trajectory_points(msg)
        traj, reasons = validate_points(names, times, points, self.arm, self.feedforward.torque)
        if traj is None:
            self._refuse(reasons, source)
            return reasons
        now = self.tick
        start = now + self.p["lead_ticks"]
        src = self.current
        guard = fence(src.sample, src.schedule, now, start)  # the current reference, now .. start - 1
        self.pub.publish(conv.sampled_to_msg(guard, self.names, src.reference_id))
        ref = departure(
            src.sample, src.schedule, start, traj.times_s, traj.positions, traj.velocities, traj.accelerations
        )
        t = np.arange(ref.num_samples) * ref.period_s
        reasons = check_reference(t, ref.position, ref.velocity, ref.acceleration, self.arm, self.feedforward.torques)
        if reasons:
            self.pub.publish(conv.sampled_to_msg(resumed(src.sample, src.schedule, now), self.names, src.reference_id))
            self._refuse(reasons, source)
            return reasons
        whole = joined(guard, ref)
        end = start + ref.num_samples - 1
        self.start(now, end, whole.window)
        self.status.report(
            StatusReporter.OK,
            f"accepted {source} of {len(traj.times_s)} points from tick {start} as reference {self.reference_id}",
        )
        self._check_joined_in_time(start)
        return Accepted(self.reference_id, start, end)

    def _check_joined_in_time(self, start: int) -> None:
        """Say so when the graph had already passed the start tick (its /clock, taken now):
        the servos then answered that tick on the reference before this one."""
        poll = getattr(self.clock_subscription, "poll", None)
        if poll is None:  # in a container: the graph waits while this node works
            return
        self.accepting = True
        try:
            poll()
        finally:
            self.accepting = False
        if self.tick > start:
            self.status.count("joined_late")
            self.status.report(
                StatusReporter.WARN,
                f"reference {self.reference_id} went out at tick {self.tick}, "
                f"after its start tick {start}: the arm joined it part-way "
                f"(raise lead_ticks)",
            )
        self.send_due()

    def _refuse(self, reasons: list[str], source: str = "trajectory") -> None:
        self.status.count("refused_trajectories")
        self.status.report(StatusReporter.WARN, f"refused {source}: " + "; ".join(reasons), reasons=" | ".join(reasons))


def main(args=None) -> int:
    # its two subscriptions are polled: the EventsExecutor (which takes no raw message)
    # runs its timers at a quarter of the SingleThreadedExecutor's CPU
    return run_node(TrajectoryNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
