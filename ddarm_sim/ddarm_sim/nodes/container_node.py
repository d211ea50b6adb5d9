"""The container layout: the graph's nodes in one process, delivered without DDS.

``ros2 run ddarm_sim container --ros-args --params-file FILE`` builds, in this order, the
nodes its ``nodes`` parameter names (default: every node of the graph), each with its own
name, parameters (from the same file), topics and status, as separate processes would
run them: recorder, trajectory, state_publisher, feedforward, servos (the composed servo
nodes of its ``joints``), controller_1.., plant. Messages between them are handed over in
the process (ddarm_control.graph.intra_process: no wake-up; the plant's and servos'
per-tick messages are CDR bytes built from their numbers, which the servos and the plant
read and the recorder writes as they are); they go through DDS only to subscribers in
other processes. A topic published in no node of the container (an external
controller's commands, a user's trajectory, a disturbance) comes through DDS.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

from ddarm_control.graph.intra_process import GraphNode, IntraProcess, install
from ddarm_control.graph.parameters import declare_parameters
from ddarm_control.graph.run import run_node, stop_signalled
from ddarm_sim.graph.node_parameters import CONTAINER_NODES as NODES
from ddarm_sim.graph.node_parameters import CONTAINER_PARAMETERS as PARAMETERS

#: how long one pass of intra-process delivery may run before timers, DDS messages and
#: signals get their turn (a few dozen ticks of the lockstep at the speed of this layout)
DELIVERY_BUDGET_S = 0.02


def build(names: list[str], nodes: list[GraphNode]) -> list[GraphNode]:
    """Append the named nodes to ``nodes`` in NODES' order (so that, if one fails, the
    caller has the ones built before it to destroy)."""
    from ddarm_control.nodes.controller_node import ControllerNode
    from ddarm_control.nodes.feedforward_node import FeedforwardNode
    from ddarm_control.nodes.servo_node import composed_servos
    from ddarm_control.nodes.trajectory_node import TrajectoryNode
    from ddarm_sim.nodes.plant_node import PlantNode
    from ddarm_sim.nodes.recorder_node import RecorderNode
    from ddarm_sim.nodes.state_publisher_node import StatePublisherNode

    unknown = [n for n in names if n not in NODES and not n.startswith("controller_")]
    if unknown:
        raise ValueError(f"parameter nodes: unknown nodes {unknown}; known: {list(NODES)}")
    makers: dict[str, Callable[[], list]] = {
        "recorder": lambda: [RecorderNode()],
        "trajectory": lambda: [TrajectoryNode()],
        "state_publisher": lambda: [StatePublisherNode()],
        "feedforward": lambda: [FeedforwardNode()],
        "servos": composed_servos,
        "plant": lambda: [PlantNode()],
    }
    order = {n: i for i, n in enumerate(NODES)}
    for name in sorted(names, key=lambda n: order["controller_i" if n.startswith("controller_") else n]):
        nodes += [ControllerNode(name)] if name.startswith("controller_") else makers[name]()
    return nodes


def main(args=None) -> int:
    import rclpy

    from ddarm_sim.nodes.recorder_node import RecorderNode

    bus = IntraProcess(running=lambda: rclpy.ok() and not stop_signalled())
    recorder: list[RecorderNode] = []

    def factory() -> list[GraphNode]:
        install(bus)
        nodes: list[GraphNode] = []
        try:
            container = GraphNode("container")
            nodes.append(container)
            build(list(declare_parameters(container, PARAMETERS)["nodes"]), nodes)
        except BaseException:  # e.g. SIGTERM while building: the recorder closes its bag
            for node in reversed(nodes):
                node.destroy_node()
            raise
        finally:
            install(None)
        bus.connect()
        recorder.extend(n for n in nodes if isinstance(n, RecorderNode))
        container.get_logger().info(f"container: {', '.join(n.get_name() for n in nodes[1:])} in one process")
        return nodes

    def between(ending: bool) -> bool:
        busy = bus.drain(DELIVERY_BUDGET_S, poll=ending)  # the last passes take what DDS holds
        for node in recorder:  # flush, discovery (its own loop does it elsewhere)
            node.housekeeping()
        return busy

    # the EventsExecutor: a message from outside the process (an external controller's
    # command) or a timer (the realtime plant's period) costs it tens of microseconds where
    # the single-threaded executor rebuilt the wait set of every node's entities (several
    # hundred: tests/bench/README.md); the raw subscriptions it cannot take (rclpy 7.1.6)
    # are polled at each delivery pass (IntraProcess.polled)
    return run_node(factory, args=args, executor_kind="events", between=between)


if __name__ == "__main__":
    sys.exit(main())
