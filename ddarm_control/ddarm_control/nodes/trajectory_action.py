"""The trajectory node's FollowJointTrajectory action server,
``/<controller_name>/follow_joint_trajectory`` (control_msgs, as ros2_controllers'
joint_trajectory_controller serves it to MoveIt, rqt and scripts).

A goal's trajectory goes the way of a trajectory on /ddarm/joint_trajectory (one
validation, one interpolation, one start tick: ``TrajectoryNode.accept``); this adapter
adds the action's semantics (trajectories/tolerances.py holds the rules):
- a goal's header stamp, when set, is its "now" (simulated time), as on the topic: a
  client that stamps its goals gets the same run every time; a stamp the graph has
  passed is refused (OLD_HEADER_TIMESTAMP);
- every goal is accepted, then checked; one that is refused (unknown or missing joints,
  times not increasing, NaN, too fast for the speed limit, out of range...) aborts at once
  with INVALID_GOAL and the reasons in ``error_string`` (a rejected goal would tell the
  client nothing: ros2_controllers#700); the arm does not move;
- the goal is judged on simulated time, at each state of /joint_states the node takes
  (subscribed while a goal runs: an idle server costs the plant no reader of its every
  tick, which in the composed bench took the graph from 0.77x to 0.60x real time):
  path tolerances while the trajectory runs, goal tolerances from its last tick,
  ``goal_time`` after it at most; feedback (desired, actual, error) every
  ``feedback_period_s`` of simulated time;
- a newer goal preempts the running one (INVALID_GOAL, "preempted"), the arm going on
  from where its reference is; a cancel brings the reference to rest within its limits
  and holds it there (CANCELED), and so does a path tolerance violated (ABORTED).
Beside the action, as the trajectory controller has them: ``/<controller_name>/query_state``
(control_msgs/srv/QueryTrajectoryState: the reference at a simulated time, from the
current reference's first tick on), ``/<controller_name>/joint_trajectory`` (a
trajectory_msgs/JointTrajectory taken as on /ddarm/joint_trajectory) and
``/<controller_name>/controller_state`` (control_msgs/msg/JointTrajectoryControllerState
every ``controller_state_period_s`` of simulated time: the reference, the measured state
and their difference at that tick; ``output`` empty, the servos' commands being theirs;
from /joint_states read as bytes, only the states of those ticks decoded). The recorder keeps
the action's feedback and status topics in the bag.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from builtin_interfaces.msg import Duration
from control_msgs.action import FollowJointTrajectory
from control_msgs.msg import JointTrajectoryControllerState
from control_msgs.srv import QueryTrajectoryState
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.task import Future
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ..graph.topics import JOINT_STATES, STATE_BACKLOG, event_qos, tick_qos
from ..messages.cdr import CdrError, ControllerStateCdr, read_joint_state
from ..ticks import cdr_stamp_ns, stamp_ns
from ..trajectories.tolerances import GoalCheck, Tolerance, judge, merged

if TYPE_CHECKING:
    from .trajectory_node import Accepted, TrajectoryNode

Result = FollowJointTrajectory.Result  # the action's result type
#: a cancelled goal's reference comes to rest this long after its start tick (s; longer
#: when the speed limit needs it): ASSUMPTION, a few of joint 1's step delay times (5.2)
STOP_S = 0.3


@dataclass
class _Goal:
    handle: ServerGoalHandle
    done: Future
    check: GoalCheck
    reference_id: int
    next_feedback_tick: int


class TrajectoryAction:
    def __init__(
        self,
        node: TrajectoryNode,
        controller_name: str,
        goal_time_s: float,
        stopped_velocity: float,
        goal_tolerance: list[Tolerance],
        feedback_period_s: float,
        poll_period_s: float,
        state_period_s: float,
    ) -> None:
        self.node = node
        self.goal_time_s, self.stopped_velocity = goal_time_s, stopped_velocity
        self.goal_tolerance = goal_tolerance
        self.feedback_ticks = max(1, node.clock.ticks_in(feedback_period_s))
        self.active: _Goal | None = None
        self.name = f"/{controller_name}/follow_joint_trajectory"
        self.server = ActionServer(
            node,
            FollowJointTrajectory,
            self.name,
            execute_callback=self.execute,
            goal_callback=lambda goal: GoalResponse.ACCEPT,  # checked in execute: refused with its reasons
            cancel_callback=lambda handle: CancelResponse.ACCEPT,
        )
        self.poll_period_s = poll_period_s
        self.states = None  # the /joint_states subscription, while a goal runs
        node.create_service(QueryTrajectoryState, f"/{controller_name}/query_state", self.on_query)
        # the trajectory controller's topic interface: a trajectory as on /ddarm/joint_trajectory
        node.create_polled_subscription(
            JointTrajectory,
            f"/{controller_name}/joint_trajectory",
            node.on_user_trajectory_bytes,
            event_qos(),
            poll_period_s,
            raw=True,
        )
        self.state_ticks = node.clock.ticks_in(state_period_s)
        if self.state_ticks > 0:
            self.pub_state = node.create_publisher(
                JointTrajectoryControllerState, f"/{controller_name}/controller_state", tick_qos()
            )
            self.state_cdr = ControllerStateCdr(node.names)  # bytes: rclpy's own end in slack
            self.state_tick = -1  # the tick of the last one published
            node.create_polled_subscription(
                JointState, JOINT_STATES, self.on_state_bytes, tick_qos(depth=STATE_BACKLOG), poll_period_s, raw=True
            )

    # -- goals ----------------------------------------------------------------------------
    async def execute(self, handle: ServerGoalHandle) -> FollowJointTrajectory.Result:
        goal = handle.request
        reasons = self._unsupported(goal)
        tolerances = None
        if not reasons:
            try:
                tolerances = self._tolerances(goal)
            except ValueError as exc:
                reasons = [str(exc)]
        code = Result.INVALID_GOAL
        stamp = goal.trajectory.header.stamp
        if not reasons and (stamp.sec or stamp.nanosec):  # stamped: that is "now", as on the topic
            at = self.node.clock.ticks_in(stamp.sec + stamp.nanosec * 1e-9)
            if at + self.node.p["lead_ticks"] < self.node.tick:
                code = Result.OLD_HEADER_TIMESTAMP
                reasons = [
                    f"stamped for tick {at}, to start at {at + self.node.p['lead_ticks']}: "
                    f"the graph is at tick {self.node.tick}"
                ]
            else:
                self.node.tick = at
        trajectory = goal.trajectory
        if not reasons and self.node.p["allow_partial_joints_goal"]:
            trajectory = self._completed(trajectory)
        accepted = None if reasons else self.node.accept(trajectory, source="goal")
        if accepted is None or isinstance(accepted, list):
            reasons = reasons or list(accepted or [])
            handle.abort()
            self.node.status.count("refused_goals")
            return Result(error_code=code, error_string="refused goal: " + "; ".join(reasons))
        assert tolerances is not None  # no reasons: the tolerances were read
        path, goal_tol, goal_time = tolerances
        if self.active is not None:
            self._finish(
                "aborted",
                Result.INVALID_GOAL,
                f"preempted by a newer goal (reference {accepted.reference_id})",
                preempted=True,
            )
        if self.states is None:  # matched before the reference starts: lead_ticks from now
            self.states = self.node.create_polled_subscription(
                JointState, JOINT_STATES, self.on_state, tick_qos(), self.poll_period_s
            )
        done = Future()
        self.active = _Goal(
            handle,
            done,
            GoalCheck(
                accepted.start_tick,
                accepted.end_tick,
                self.node.clock.ticks_in(goal_time),
                path,
                goal_tol,
                self.stopped_velocity,
            ),
            accepted.reference_id,
            accepted.start_tick,
        )
        return await done

    def _completed(self, trajectory: JointTrajectory) -> JointTrajectory:
        """A partial goal's trajectory with the joints it leaves out held where the current
        reference has them at the goal's start (their velocities and accelerations, when
        the goal gives the others', zero); a goal naming an unknown joint or a joint twice
        is left as it is, for the validation to refuse with its reason."""
        names = list(trajectory.joint_names)
        missing = [n for n in self.node.names if n not in names]
        src = self.node.source
        if not missing or src is None or any(n not in self.node.names for n in names) or len(set(names)) < len(names):
            return trajectory
        at = src.at(self.node.tick + self.node.p["lead_ticks"]).position[0]
        held = [float(at[self.node.names.index(n)]) for n in missing]
        points = []
        for p in trajectory.points:
            q = JointTrajectoryPoint(time_from_start=p.time_from_start, positions=[*p.positions, *held])
            if len(p.velocities):
                q.velocities = [*p.velocities, *([0.0] * len(missing))]
            if len(p.accelerations):
                q.accelerations = [*p.accelerations, *([0.0] * len(missing))]
            points.append(q)
        return JointTrajectory(header=trajectory.header, joint_names=names + missing, points=points)

    def _unsupported(self, goal) -> list[str]:
        if goal.multi_dof_trajectory.points or goal.multi_dof_trajectory.joint_names:
            return ["multi_dof_trajectory: the arm has no multi-DOF joints"]
        if goal.component_path_tolerance or goal.component_goal_tolerance:
            return ["component tolerances: the arm has no multi-DOF joints"]
        return []

    def _tolerances(self, goal) -> tuple[tuple[Tolerance, ...], tuple[Tolerance, ...], float]:
        names = self.node.names
        path = {n: Tolerance() for n in names}  # path tolerances: not checked unless given
        goal_tol = dict(zip(names, self.goal_tolerance))
        for given, table in ((goal.path_tolerance, path), (goal.goal_tolerance, goal_tol)):
            for t in given:
                if t.name not in table:
                    raise ValueError(f"a tolerance names {t.name!r}, not a joint of the arm")
                table[t.name] = merged(table[t.name], t.position, t.velocity, t.acceleration)
        d = goal.goal_time_tolerance
        goal_time = d.sec + d.nanosec * 1e-9 or self.goal_time_s
        if not (goal_time > 0 and math.isfinite(goal_time)):
            raise ValueError(f"goal_time_tolerance must be >= 0, got {goal_time}")
        return tuple(path[n] for n in names), tuple(goal_tol[n] for n in names), goal_time

    def on_query(self, request: QueryTrajectoryState.Request, response: QueryTrajectoryState.Response):
        """``~/query_state``: the reference at a simulated time, from the current
        reference's first tick on (after its end: the point it holds)."""
        src = self.node.source
        tick = self.node.clock.at_or_before(stamp_ns(request.time))
        if src is None or tick < src.schedule.first:
            response.success = False
            first = "none" if src is None else f"from tick {src.schedule.first}"
            response.message = f"tick {tick} is before the current reference ({first}): not kept"
            return response
        ref = src.at(tick)
        response.success, response.message, response.name = True, f"the reference at tick {tick}", self.node.names
        response.position = ref.position[0].tolist()
        response.velocity = ref.velocity[0].tolist()
        response.acceleration = ref.acceleration[0].tolist()
        return response

    # -- ~/controller_state ------------------------------------------------------------
    def on_state_bytes(self, data: bytes, info=None) -> None:
        """A /joint_states as its bytes: decoded only when its tick is one to publish
        ~/controller_state for (and a reference runs)."""
        ns = cdr_stamp_ns(data)
        tick = None if ns is None else self.node.clock.exact(ns)
        src = self.node.source
        if tick is None or tick % self.state_ticks or src is None or tick <= self.state_tick:
            return  # off-rate, no reference yet, or a re-sent state (already published)
        try:
            state = read_joint_state(data)
        except CdrError:
            return  # the servos refuse it on their statuses
        if list(state.name) != self.node.names:
            return
        ref = src.at(tick)
        p, v = ref.position[0], ref.velocity[0]
        arrays = (p, v, ref.acceleration[0], state.position, state.velocity, p - state.position, v - state.velocity)
        self.pub_state.publish(self.state_cdr.encode(state.sec, state.nanosec, arrays))
        self.state_tick = tick

    # -- judging, on simulated time -----------------------------------------------------
    def on_state(self, msg: JointState, info: dict | None = None) -> None:
        g = self.active
        if g is None:
            return
        if g.handle.is_cancel_requested:
            self._cancel()
            return
        stamp = msg.header.stamp
        tick = self.node.clock.at_or_before(stamp_ns(stamp))
        src = self.node.source
        if src is None or src.reference_id != g.reference_id or list(msg.name) != self.node.names:
            return
        ref = src.at(tick)
        position, velocity = np.asarray(msg.position, dtype=float), np.asarray(msg.velocity, dtype=float)
        error_p, error_v = ref.position[0] - position, ref.velocity[0] - velocity
        if tick >= g.next_feedback_tick:
            g.next_feedback_tick = tick + self.feedback_ticks
            g.handle.publish_feedback(self._feedback(msg, ref, position, velocity, error_p, error_v))
        outcome = judge(g.check, self.node.names, tick, error_p, error_v, velocity)
        if outcome is not None:
            kind, reason = outcome
            if kind == "path_tolerance_violated":  # the arm stops where it is and holds, as the JTC's
                held = self._to_rest("abort")
                reason += f"; the arm holds from tick {held.end_tick}" if held else "; no stop within the limits"
            code = {
                "succeeded": Result.SUCCESSFUL,
                "path_tolerance_violated": Result.PATH_TOLERANCE_VIOLATED,
                "goal_tolerance_violated": Result.GOAL_TOLERANCE_VIOLATED,
            }[kind]
            self._finish("succeeded" if kind == "succeeded" else "aborted", code, reason)

    def _feedback(self, msg, ref, position, velocity, error_p, error_v):
        fb = FollowJointTrajectory.Feedback(joint_names=self.node.names)
        fb.header.stamp = msg.header.stamp
        fb.desired = JointTrajectoryPoint(positions=ref.position[0].tolist(), velocities=ref.velocity[0].tolist())
        fb.actual = JointTrajectoryPoint(positions=position.tolist(), velocities=velocity.tolist())
        fb.error = JointTrajectoryPoint(positions=error_p.tolist(), velocities=error_v.tolist())
        return fb

    def _finish(self, how: str, code: int, reason: str, preempted: bool = False) -> None:
        g, self.active = self.active, None
        if g is None:
            return
        if not preempted and self.states is not None:
            self.node.destroy_polled_subscription(self.states)
            self.states = None
        getattr(g.handle, "succeed" if how == "succeeded" else "abort" if how == "aborted" else "canceled")()
        self.node.status.report(
            self.node.status.OK if code == Result.SUCCESSFUL else self.node.status.WARN,
            f"goal {how} (reference {g.reference_id}): {reason}",
        )
        g.done.set_result(Result(error_code=code, error_string=reason))

    def _cancel(self) -> None:
        held = self._to_rest("cancel")
        if held is not None:
            self._finish("canceled", Result.SUCCESSFUL, f"canceled: the arm holds from tick {held.end_tick}")
        else:
            self._finish("canceled", Result.SUCCESSFUL, "canceled: no stop within the limits; the reference goes on")

    def _to_rest(self, source: str) -> Accepted | None:
        """Bring the reference to rest and hold it: from its start tick, a point at the
        uniform-deceleration distance ahead, STOP_S later (longer if the limits need it).
        None: no such stop within the limits (the reference goes on)."""
        src, tick = self.node.source, self.node.tick
        assert src is not None  # a goal runs on a reference
        start = tick + self.node.p["lead_ticks"]
        now = src.at(start)
        for stop_s in (STOP_S, 2 * STOP_S, 4 * STOP_S, 8 * STOP_S):
            target = now.position[0] + now.velocity[0] * stop_s / 2
            hold = JointTrajectory(
                joint_names=self.node.names,
                points=[
                    JointTrajectoryPoint(
                        positions=target.tolist(),
                        time_from_start=Duration(sec=int(stop_s), nanosec=round(stop_s % 1 * 1e9)),
                    )
                ],
            )
            accepted = self.node.accept(hold, source=source)
            if not isinstance(accepted, list):
                return accepted
        return None
