"""``ddarm simulate``: a scenario run in-process through the same core objects.

The loop does per tick exactly what the graph does (plant node, six servo nodes,
feedforward node, trajectory node), in the same order and with the same float64
values, so a lockstep graph run and this function give the same bits:
  at tick k: the plant's measurement for t_k -> each servo: u_k -> plant.step(u_k).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import overload

import numpy as np

from ddarm_control.controllers import Controller, command_of, make_controller, tick_inputs
from ddarm_control.feedforward import Feedforward
from ddarm_control.joint_servo import Command, joint_servo
from ddarm_control.servo import ServoLaw, compiled_spec, servo_law
from ddarm_description.indirect_drive import select_arm
from ddarm_description.params import ArmParams, load_arm_params
from ddarm_sim.analysis.tape import BYTES_PER_ROW, StreamedTape, Tape, TapeBuilder, TapeStream
from ddarm_sim.plant.disturbance import Disturbance
from ddarm_sim.plant.plant import Plant
from ddarm_sim.runs.plan import RunPlan, run_plan
from ddarm_sim.runs.scenario import Scenario, check_room


@dataclass
class Graph:
    """The controllers of a scenario, as the nodes would build them."""

    servos: list[ServoLaw]
    controllers: list[Controller]  # the scenario's ``controllers``, for the other joints
    feedforward: Feedforward


def build_controllers(s: Scenario, params: ArmParams, plan: RunPlan) -> Graph:
    servos = [servo_law(plan.servos[j].config(params, j), s.plant.core) for j in params.joint_names]
    controllers = [
        make_controller(c.class_path, params, c.joints, s.period_s, s.q_design, c.options) for c in s.controllers
    ]
    return Graph(servos, controllers, Feedforward(params, s.feedforward.components, s.feedforward.payload_kg))


@overload
def simulate(
    scenario: Scenario,
    params: ArmParams | None = None,
    progress: Callable[[int, int], None] | None = None,
    tape: TapeBuilder | None = None,
    plant_params: ArmParams | None = None,
) -> Tape: ...


@overload
def simulate(
    scenario: Scenario,
    params: ArmParams | None = None,
    progress: Callable[[int, int], None] | None = None,
    *,
    tape: TapeStream,
    plant_params: ArmParams | None = None,
) -> StreamedTape: ...


def simulate(
    scenario: Scenario,
    params: ArmParams | None = None,
    progress: Callable[[int, int], None] | None = None,
    tape: TapeBuilder | TapeStream | None = None,
    plant_params: ArmParams | None = None,
) -> Tape | StreamedTape:
    """The run, on ``tape``: by default a ``TapeBuilder`` (the whole tape in memory,
    refused up front when it would not fit: ``check_room``); a ``TapeStream`` writes it
    to files as it goes (``ddarm simulate``), in memory bounded whatever the length.
    The reference and its feedforward are computed one window (``WINDOW_TICKS``) at a time.
    ``params``: the arm the controllers know (default: the data file's); ``plant_params``:
    the arm the plant is, where it differs from that (a sweep's model error)."""
    params = select_arm(scenario.arm, params or load_arm_params())
    truth = params if plant_params is None else select_arm(scenario.arm, plant_params)
    n = scenario.num_ticks
    if tape is None:
        check_room(
            scenario,
            scenario.name,
            BYTES_PER_ROW,
            "`ddarm simulate` holds its tape whole in memory; `ddarm simulate --out DIR` writes it to DIR as it runs",
        )
        tape = TapeBuilder(n + 1)
    plan = run_plan(scenario)
    plant = Plant(truth, plan.plant, scenario.q0)
    graph = build_controllers(scenario, params, plan)
    dist_tick, dist = plan.disturbance or (-1, None)
    m = plant.measure()
    # the servo nodes' core, fed as the nodes feed it: each joint's columns of the reference
    # and of the feedforward computed for it (reference 1), one window at a time
    own = set(scenario.servo_joints)
    servos = [
        (i, joint_servo(law, scenario.period_s)) for i, law in enumerate(graph.servos) if params.joint_names[i] in own
    ]
    if plant.config.core == "compiled" and not graph.controllers:
        _run_compiled(scenario, params, plant, graph, tape, progress, dist, dist_tick)
        return tape.build()
    limit = np.asarray(params.input_limit)
    add_velocity_term = graph.feedforward.add_velocity_term
    for ref in scenario.sampled_windows(params):
        feedforward = graph.feedforward.torques(ref.position, ref.velocity, ref.acceleration)
        for i, servo in servos:
            servo.set_reference(ref.joint(i), 1)
            servo.set_feedforward(1, feedforward[:, i].copy(), add_velocity_term, ref.start_tick, n)
        for row, k in enumerate(range(ref.start_tick, ref.start_tick + ref.num_samples)):
            position, velocity = m.position.tolist(), m.velocity.tolist()
            u, uff, brake, sat = [0.0] * 6, [0.0] * 6, [False] * 6, [False] * 6
            for i, servo in servos:
                out = servo.answer(k, position[i], velocity[i])
                if not isinstance(out, Command):  # its reference and feedforward are set above
                    raise RuntimeError(f"the servo of joint {i + 1} is waiting at tick {k}: {out}")
                u[i], uff[i], brake[i], sat[i] = out.voltage, out.feedforward, out.brake_active, out.saturated
            if graph.controllers:  # as the controller nodes build their inputs from the messages
                inputs = tick_inputs(
                    k,
                    scenario.period_s,
                    position,
                    velocity,
                    (ref.position[row], ref.velocity[row], ref.acceleration[row]),
                    feedforward[row],
                )
                for controller in graph.controllers:
                    for i, volts in zip(controller.indices, command_of(controller, inputs).tolist()):
                        u[i], sat[i] = volts, abs(volts) > limit[i]
            tape.row(
                k,
                time_s=k * scenario.period_ns * 1e-9,  # a tick's time as the bags have it (stamp ns)
                position=m.position,
                velocity=m.velocity,
                true_position=m.true_position,
                true_velocity=m.true_velocity,
                reference_position=ref.position[row],
                reference_velocity=ref.velocity[row],
                feedforward=uff,
                brake=brake,
                saturated=sat,
            )
            if k == n:
                break
            if dist is not None and k == dist_tick:
                plant.set_disturbance(dist)
            m = plant.step(u)
            tape.row(k, voltage=m.voltage, torque=m.torque)
            if progress is not None and (k % 1000 == 0):
                progress(k, n)
    return tape.build()


#: ticks of the compiled loop between two returns to Python (progress, the tape)
CHUNK_TICKS = 1000


def _run_compiled(
    scenario: Scenario,
    params: ArmParams,
    plant: Plant,
    graph: Graph,
    tape: TapeBuilder | TapeStream,
    progress: Callable[[int, int], None] | None,
    dist: Disturbance | None,
    dist_tick: int,
) -> None:
    """The loop above for the paper's servos alone, CHUNK_TICKS at a time in the compiled
    core (``Plant.run_servo_ticks``): the same ticks in the same order with the same
    numbers, so it gives the graph's bits (tests/test_same_bits.py)."""
    import ddarm_core

    n = scenario.num_ticks
    own = set(scenario.servo_joints)
    joints = [i for i, name in enumerate(params.joint_names) if name in own]
    bank = ddarm_core.ServoBank([compiled_spec(graph.servos[i].config) for i in joints], joints)
    add_velocity_term = graph.feedforward.add_velocity_term
    for ref in scenario.sampled_windows(params):
        feedforward = graph.feedforward.torques(ref.position, ref.velocity, ref.acceleration)
        k, last = ref.start_tick, min(ref.start_tick + ref.num_samples - 1, n)
        while k <= last:
            if dist is not None and k == dist_tick:
                plant.set_disturbance(dist)
            end = min(last, k + CHUNK_TICKS - 1)
            if dist is not None and k < dist_tick <= end:
                end = dist_tick - 1  # the disturbance acts from its tick's step on
            rows = slice(k - ref.start_tick, end - ref.start_tick + 1)
            count = end - k + 1
            blocks = plant.run_servo_ticks(
                bank,
                count,
                (ref.position[rows], ref.velocity[rows], feedforward[rows]),
                add_velocity_term,
                final_row=end == n,
            )
            tape.rows(
                k,
                time_s=np.arange(k, end + 1) * scenario.period_ns * 1e-9,  # as the bags have it
                reference_position=ref.position[rows],
                reference_velocity=ref.velocity[rows],
                **dict(zip(COMPILED_BLOCKS, blocks)),
            )
            if progress is not None:
                progress(end, n)
            k = end + 1


COMPILED_BLOCKS = (
    "position",
    "velocity",
    "true_position",
    "true_velocity",
    "feedforward",
    "brake",
    "saturated",
    "voltage",
    "torque",
)
