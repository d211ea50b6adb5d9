"""The nodes' executables (``ros2 run ddarm_control servo``, ...): each runs its node's
``main`` behind a guard installed before the node's modules are imported.

Importing a node takes about a second (rclpy, numpy, pinocchio), and until ``run_node``
installs its handlers Python's own SIGINT handler raised KeyboardInterrupt wherever the
import was: a traceback and exit status 1 for a node signalled early in its start-up
(1 start in 60-100 signalled at a random moment of its first 2 s). The guard records a
SIGINT or SIGTERM that comes meanwhile; the node then sees it as one that came after its
handlers existed (``run.stop_signalled``) and ends cleanly. Only the executables import
this module: a process that imports the nodes for their declarations keeps its handlers.
"""

from __future__ import annotations

import importlib
import signal
from collections.abc import Callable

_EARLY: list[int] = []
for _sig in (signal.SIGINT, signal.SIGTERM):
    signal.signal(_sig, lambda n, f: _EARLY.append(n))


def entry_point(target: str) -> Callable[[], int]:
    """The executable of ``package.module:function`` (a node's ``main``)."""

    def main() -> int:
        module, function = target.split(":")
        run = getattr(importlib.import_module(module), function)
        from ddarm_control.graph import run as node_run

        for sig in (signal.SIGINT, signal.SIGTERM):  # from now on straight to the node's record
            signal.signal(sig, lambda n, f: node_run._SIGNALLED.append(n))
        node_run._SIGNALLED.extend(_EARLY)
        return run()

    return main


servo = entry_point("ddarm_control.nodes.servo_node:main")
servos = entry_point("ddarm_control.nodes.servo_node:main_composed")
feedforward = entry_point("ddarm_control.nodes.feedforward_node:main")
trajectory = entry_point("ddarm_control.nodes.trajectory_node:main")
controller = entry_point("ddarm_control.nodes.controller_node:main")
