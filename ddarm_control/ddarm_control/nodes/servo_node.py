"""The servo node of one joint (Fig. 3): a thin adapter over the servo law (servo.py).

Subscribes:
  /joint_states          sensor_msgs/JointState         measured position, velocity
  /ddarm/reference       ddarm_msgs/SampledTrajectory   theta_r, theta'_r per tick
  /ddarm/feedforward     ddarm_msgs/FeedforwardTorque   tau_r per tick (eq. 18)
Publishes:
  /ddarm/<joint>/command      ddarm_msgs/JointCommand   u for the tick it answers
  /ddarm/<joint>/servo_state  ddarm_msgs/ServoState     error, u_ff, u, brake, lag
  /ddarm/<node>/status        diagnostic_msgs/DiagnosticArray
Answers each lockstep tick once (a re-sent state gets the cached answer, so the
servo's state never advances twice), and only with the reference and, when
``require_feedforward``, the feedforward computed for that reference. Gains are
designed by ddarm_control.controller.JointServoChoice.config from the parameters below.
Run one process per joint (``servo``) or all six in one (``servos``). Composed, the
process subscribes to each shared input once and hands every message to the six nodes
(what rclcpp's intra-process communication does for C++ components): one delivery per
tick instead of six, the same messages, the same answers; with compiled laws, one call of
the compiled core answers a state for all six (``composed_answers``), each node then
publishing its own command.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable

from builtin_interfaces.msg import Time
from rclpy.node import Node
from sensor_msgs.msg import JointState

from ddarm_control.graph.node_parameters import COMPOSED_SERVOS_PARAMETERS as COMPOSED_PARAMETERS
from ddarm_control.graph.node_parameters import SERVO_PARAMETERS as PARAMETERS
from ddarm_description.indirect_drive import select_arm
from ddarm_description.params import load_arm_params
from ddarm_msgs.msg import FeedforwardTorque, JointCommand, SampledTrajectory
from ddarm_msgs.msg import ServoState as ServoStateMsg

from ..controller import JointServoChoice
from ..graph import conversions as conv
from ..graph.intra_process import GraphNode
from ..graph.parameters import config_from, declare_parameters
from ..graph.run import release_memory, run_node
from ..graph.status import StatusReporter
from ..graph.topics import (
    FEEDFORWARD,
    JOINT_STATES,
    JOINTS,
    REFERENCE,
    command_topic,
    latched_reader_qos,
    servo_state_topic,
    tick_qos,
)
from ..joint_servo import REPEAT, WAITING, Command, CompiledJointServo, CompiledServos, Waiting, joint_servo
from ..messages.cdr import CdrError, JointCommandCdr, JointStateCdr, State
from ..servo import servo_law
from ..ticks import TickClock


class ServoNode(GraphNode):
    def __init__(self, node_name: str = "servo", joint: str | None = None, subscribe_inputs: bool = True) -> None:
        super().__init__(node_name)
        p = declare_parameters(self, PARAMETERS)
        self.arm = select_arm(p["arm"], load_arm_params())
        self.names = list(self.arm.joint_names)
        self.joint = joint or p["joint"]
        self.index = self.arm.index(self.joint)
        self.clock = TickClock.from_rate(p["control_rate_hz"])
        config = config_from(JointServoChoice, p).config(self.arm, self.joint)
        self.law = servo_law(config, p["core"] or None)
        self.core = joint_servo(self.law, self.clock.period_s, p["require_feedforward"])
        # the answer to the latest tick, sent again for each re-sent state (a recorder that
        # matched late gets it: the plant re-sends tick 0 until the recorder is recording)
        self.answered_msg: bytes | None = None
        self.answered_state: ServoStateMsg | None = None
        self.waiting_state: State | None = None  # the latest state, waiting for a window
        self.publish_servo_state = p["publish_servo_state"]
        self.status = StatusReporter(self, self.get_name())
        qos = tick_qos(p["qos"])
        self.pub_cmd = self.create_publisher(JointCommand, command_topic(self.joint), qos)
        self.command_cdr = JointCommandCdr(self.joint)  # the command as CDR built from its numbers
        self.pub_state = self.create_publisher(ServoStateMsg, servo_state_topic(self.joint), qos)
        self.qos = qos
        if subscribe_inputs:  # composed: composed_servos' fan-out subscribes for all six
            subscribe_states(self, [self], qos)
            self.create_subscription(SampledTrajectory, REFERENCE, self.on_reference, latched_reader_qos())
            self.create_subscription(FeedforwardTorque, FEEDFORWARD, self.on_feedforward, latched_reader_qos())
        self.last_state_at: float | None = None
        self.reported_missing: set[str] = set()
        self.p = p
        self.create_timer(0.25, self.watchdog)
        c = self.law.config
        self.get_logger().info(
            f"servo {self.joint} ready: Kp {c.kp:.4g} V/rad, Kv {c.kv:.4g} V s/rad, "
            f"brake {'on' if c.speed_limit.brake_factor > 1 else 'off'}, "
            f"lag {'on' if c.lag else 'off'}"
        )

    def on_reference(self, msg: SampledTrajectory) -> None:
        try:
            ref = conv.msg_to_sampled(msg, self.names)
        except ValueError as exc:
            self.status.refuse("reference", str(exc))
            return
        # this joint's columns of the latest window only
        self.core.set_reference(ref.joint(self.index), msg.reference_id)
        del ref, msg
        release_memory()
        self._answer_waiting_state()

    def on_feedforward(self, msg: FeedforwardTorque) -> None:
        try:
            torque = conv.msg_to_feedforward(msg, self.names)
        except ValueError as exc:
            self.status.refuse("feedforward", str(exc))
            return
        self.core.set_feedforward(
            msg.reference_id, torque[:, self.index].copy(), msg.add_velocity_term, msg.start_tick, msg.end_tick
        )
        del torque, msg
        release_memory()
        self._answer_waiting_state()

    def _answer_waiting_state(self) -> None:
        """The state that waited for this window is answered now, not at its re-send
        (which the plant sends ever less often while a tick waits)."""
        state, self.waiting_state = self.waiting_state, None
        if state is not None:
            self._answer(state)

    def watchdog(self) -> None:
        """Report a plant or feedforward node that has gone (the servo only ever answers
        states, so without the plant it stops commanding by construction)."""

        timeout = self.p["state_timeout_s"]
        if (
            self.last_state_at is not None
            and time.monotonic() - self.last_state_at > timeout
            and "plant" not in self.reported_missing
        ):
            self.reported_missing.add("plant")
            self.status.report(
                StatusReporter.ERROR, f"no state from the plant for {timeout:g} s: not commanding {self.joint}"
            )
        if (
            self.core.has_feedforward
            and self.count_publishers(FEEDFORWARD) == 0
            and "feedforward" not in self.reported_missing
        ):
            # DDS notices a killed node when its lease runs out (Fast DDS: about 20 s)
            self.reported_missing.add("feedforward")
            self.core.feedforward_gone = True
            self.status.report(
                StatusReporter.WARN,
                "feedforward node gone: continuing with the torques "
                "already received (feedback alone for new references)",
            )

    def on_state(self, state: State, answer: bytes | int | str | None = None) -> None:
        """A state to answer, or (``answer``) this joint's answer to it already computed
        with the other composed servos' (CompiledServos)."""
        self.last_state_at = time.monotonic()
        if "plant" in self.reported_missing:
            self.reported_missing.discard("plant")
            self.status.report(StatusReporter.OK, "state from the plant again")
        if answer is None:
            self._answer(state)
        elif answer.__class__ is bytes:  # a new command
            self.waiting_state = None
            self.pub_cmd.publish(answer)
            self.answered_msg = answer
        elif answer == REPEAT:
            self.waiting_state = None
            self.pub_cmd.publish(self.answered_msg)
        elif answer in WAITING:
            self._wait(state, WAITING[answer])
        else:  # a reading not finite, or an answer that failed: as this node alone says it
            self._answer(state)

    def _wait(self, state: State, why: Waiting) -> None:
        self.waiting_state = state if why in (Waiting.REFERENCE, Waiting.FEEDFORWARD) else None
        self.status.count(why.value)  # (a state waits for its window, answered when it comes)

    def _answer(self, state: State) -> None:
        self.waiting_state = None
        tick = self.clock.tick_of(state)  # (a State has sec and nanosec, as a Time)
        if tick is None:
            self.status.refuse("joint_state", f"stamp {state.sec}.{state.nanosec:09d} s is not a tick's time")
            return
        try:
            i = state.name.index(self.joint)
            position, velocity = float(state.position[i]), float(state.velocity[i])
        except (ValueError, IndexError):
            self.status.refuse("joint_state", f"no {self.joint} position/velocity in names {list(state.name)}")
            return
        if not (math.isfinite(position) and math.isfinite(velocity)):
            self.status.refuse("joint_state", f"{self.joint}: non-finite position {position} / velocity {velocity}")
            return
        out = self.core.answer(tick, position, velocity)
        if isinstance(out, Waiting):
            self._wait(state, out)
            return
        if out.repeat:  # a re-sent state: the same answer
            self.pub_cmd.publish(self.answered_msg)
            if self.answered_state is not None:
                self.pub_state.publish(self.answered_state)
            return
        self._publish(out, state.sec, state.nanosec, position, velocity)

    def _publish(self, out: Command, sec: int, nanosec: int, position: float, velocity: float) -> None:
        cmd = self.command_cdr.encode(
            sec, nanosec, out.tick, out.voltage, out.feedforward, out.error, out.brake_active, out.reference_id
        )
        self.pub_cmd.publish(cmd)
        self.answered_msg = cmd
        if not self.publish_servo_state:
            return
        st = ServoStateMsg(
            joint_name=self.joint,
            tick=out.tick,
            reference=out.reference_position,
            measured_position=position,
            measured_velocity=velocity,
            error=out.error,
            feedforward=out.feedforward,
            voltage=out.voltage,
            brake_active=out.brake_active,
            lag_state=out.lag_state,
        )
        st.header.stamp = Time(sec=sec, nanosec=nanosec)
        self.pub_state.publish(st)
        self.answered_state = st


def fan_out(nodes: list[ServoNode], handler: str):
    """A callback that hands its message to each node's ``handler`` in order."""

    handlers = [(node, getattr(node, handler)) for node in nodes]

    def deliver(msg) -> None:
        for node, handle in handlers:
            try:
                handle(msg)
            except Exception as exc:  # one node's failure must not starve the others
                node.get_logger().error(f"{handler} failed, node keeps running: {exc!r}")

    return deliver


def subscribe_states(owner: GraphNode, nodes: list[ServoNode], qos) -> None:
    """``owner``'s /joint_states subscription, each state read once and handed to
    ``nodes`` in order: from its CDR bytes (messages/cdr.py: no JointState object is built;
    bytes that are no JointState are refused on each node's status), or from the object
    (in a container, a state from DDS: a plant outside the process)."""

    deliver = fan_out(nodes, "on_state")
    reader = JointStateCdr(JOINTS)  # the plant's names: read at fixed offsets
    together = composed_answers(nodes, reader.names, deliver)

    def take(data) -> None:
        if not isinstance(data, bytes):
            deliver(conv.state_of(data))
            return
        try:
            state = reader.read(data)
        except CdrError as exc:
            for node in nodes:
                node.status.refuse("joint_state", f"{len(data)} bytes that are no JointState: {exc}")
            return
        (together or deliver)(state)

    owner.create_tick_subscription(JointState, JOINT_STATES, take, qos)


def composed_answers(nodes: list[ServoNode], names: tuple[str, ...], each: Callable[[State], None]):
    """For composed servos whose laws are compiled, on one clock, none publishing its
    ServoState: a callback that answers a state of ``names`` for all of them in one call
    of the compiled core (CompiledServos: about 1 us a joint where each node's own answer
    took about 2.5) and hands each node its answer; any other state goes to ``each`` (every
    node answers it itself: ``fan_out``). None for other servos."""
    cores = [n.core for n in nodes if isinstance(n.core, CompiledJointServo) and not n.publish_servo_state]
    if (
        len(nodes) < 2
        or len(cores) != len(nodes)
        or len({n.clock.period_ns for n in nodes}) != 1
        or any(n.joint not in names for n in nodes)
    ):
        return None
    servos = CompiledServos(cores, [names.index(n.joint) for n in nodes], [n.command_cdr.layout for n in nodes])
    clock = nodes[0].clock

    def answer(state: State) -> None:
        tick = clock.tick_of(state)
        if tick is None or state.name is not names:  # refused, or read by rclpy: each node on its own
            each(state)
            return
        for node, out in zip(nodes, servos.answer(tick, state.sec, state.nanosec, state.position, state.velocity)):
            try:
                node.on_state(state, out)
            except Exception as exc:  # as fan_out: one node's failure must not starve the others
                node.get_logger().error(f"on_state failed, node keeps running: {exc!r}")

    return answer


def main(args=None) -> int:
    """One servo node (``ros2 run ddarm_control servo --ros-args -p joint:=joint_4``)."""
    return run_node(ServoNode, args=args)


def composed_servos() -> list[Node]:
    """The servo nodes servo_<joint> of the ``servos`` node's ``joints`` (all six by
    default), whose shared inputs are taken once by the ``servos`` node and handed to
    each servo node in joint order."""
    owner = GraphNode("servos")
    joints = declare_parameters(owner, COMPOSED_PARAMETERS)["joints"]
    if not joints:
        raise ValueError("parameter joints: no joint to run a servo for")
    nodes = [ServoNode(f"servo_{j}", j, subscribe_inputs=False) for j in JOINTS if j in joints]

    subscribe_states(owner, nodes, nodes[0].qos)
    owner.create_subscription(SampledTrajectory, REFERENCE, fan_out(nodes, "on_reference"), latched_reader_qos())
    owner.create_subscription(FeedforwardTorque, FEEDFORWARD, fan_out(nodes, "on_feedforward"), latched_reader_qos())
    owner.get_logger().info(f"servos of {', '.join(joints)} composed in one process")
    return [*nodes, owner]


def main_composed(args=None) -> int:
    """The servo nodes (all six unless ``-p joints:=[...]``) in one process, one executor."""
    return run_node(composed_servos, args=args)


if __name__ == "__main__":
    sys.exit(main())
