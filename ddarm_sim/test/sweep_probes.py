"""Metric functions for tests/test_sweeps.py's sweeps (``metric_function`` in a spec):
imported by the Dask workers by name, so a module of its own."""

from __future__ import annotations

import os
import signal
from pathlib import Path


def fails_with_a_payload(tape, scenario) -> dict:
    """Raises for a point with a payload: that point fails, the others go on."""
    if scenario.plant.payload_kg > 0:
        raise RuntimeError(f"no metric for a payload of {scenario.plant.payload_kg} kg")
    return {}


def kills_its_worker_once(tape, scenario) -> dict:
    """The first call anywhere (no marker file yet) kills the worker process it runs in,
    mid-task, as the OOM killer would; the task then runs again on a worker."""
    marker = Path(os.environ["DDARM_SWEEP_KILL_MARKER"])
    if not marker.exists():
        marker.write_text(str(os.getpid()))
        os.kill(os.getpid(), signal.SIGKILL)
    return {}
