"""The nodes' executables (``ros2 run ddarm_control servo``, ...): each runs its node's
``main`` behind a guard installed before the node's modules are imported.

Importing a node takes about a second (rclpy, numpy, pinocchio), many on a loaded
machine, and until ``run_node`` installs its handlers Python's own SIGINT handler raised
KeyboardInterrupt wherever the import was: a traceback and exit status 1 for a node
signalled early in its start-up. The guard ends a process signalled during its imports at
once, by the signal's default action (exit status -2 or -15, as a process signalled before
Python ran any of DDArm's code): nothing exists yet that needs a clean end (no ROS
context, no file), and finishing the start-up only to stop would keep the signaller
waiting for it. From the end of the imports on, a signal goes to ``run_node``'s record and
the node ends cleanly. A SIGINT that came earlier still, while the interpreter started,
and that the interpreter reported and went on from, ends the process as the guard is
installed. Only the executables import this module: a process that imports the nodes for
their declarations keeps its handlers.
"""

from __future__ import annotations

import importlib
import os
import signal
import sys
from collections.abc import Callable


def _end_by_default_action(sig: int, frame: object) -> None:
    signal.signal(sig, signal.SIG_DFL)
    os.kill(os.getpid(), sig)


for _sig in (signal.SIGINT, signal.SIGTERM):
    signal.signal(_sig, _end_by_default_action)

# A SIGINT during the interpreter's own start that CPython reported and went on from: 3.11
# prints "Failed checking if argv[0] is an import path entry" and the KeyboardInterrupt
# (PyErr_Print, which keeps it as sys.last_value), then runs the program, which would
# never hear of the signal. It was for this process: end as it asked.
if isinstance(getattr(sys, "last_value", None), KeyboardInterrupt):
    _end_by_default_action(signal.SIGINT, None)


def entry_point(target: str) -> Callable[[], int]:
    """The executable of ``package.module:function`` (a node's ``main``)."""

    def main() -> int:
        module, function = target.split(":")
        run = getattr(importlib.import_module(module), function)
        from ddarm_control.graph import run as node_run

        for sig in (signal.SIGINT, signal.SIGTERM):  # from now on to the node's record: a clean end
            signal.signal(sig, lambda n, f: node_run._SIGNALLED.append(n))
        return run()

    return main


servo = entry_point("ddarm_control.nodes.servo_node:main")
servos = entry_point("ddarm_control.nodes.servo_node:main_composed")
feedforward = entry_point("ddarm_control.nodes.feedforward_node:main")
trajectory = entry_point("ddarm_control.nodes.trajectory_node:main")
controller = entry_point("ddarm_control.nodes.controller_node:main")
