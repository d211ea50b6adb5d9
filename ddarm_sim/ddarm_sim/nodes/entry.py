"""The simulator's node executables (``ros2 run ddarm_sim plant``, ...), behind the guard
of ddarm_control/nodes/entry.py: a signal during a node's imports ends it at once, by
the signal's default action; after them, cleanly (run_node)."""

from __future__ import annotations

from ddarm_control.nodes.entry import entry_point

plant = entry_point("ddarm_sim.nodes.plant_node:main")
recorder = entry_point("ddarm_sim.nodes.recorder_node:main")
state_publisher = entry_point("ddarm_sim.nodes.state_publisher_node:main")
container = entry_point("ddarm_sim.nodes.container_node:main")
foxglove_view = entry_point("ddarm_sim.nodes.view_node:main")
