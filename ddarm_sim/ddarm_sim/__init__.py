"""DDArm's simulator: the plant, runs (simulate, launch, replay), bags and analysis.

    from ddarm_sim import find_scenario, load_scenario, simulate, step_metrics
    tape = simulate(load_scenario(find_scenario("step_joint_6")))

The nodes (``ddarm_sim.nodes``) and the pytest plugin (``ddarm_sim.testing``) are not
part of this API.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ddarm_description.lazy import lazy_exports

_EXPORTS = {
    "Plant": "ddarm_sim.plant.plant",
    "PlantConfig": "ddarm_sim.plant.plant",
    "Measurement": "ddarm_sim.plant.plant",
    "Disturbance": "ddarm_sim.plant.disturbance",
    "Scenario": "ddarm_sim.runs.scenario",
    "load_scenario": "ddarm_sim.runs.scenario",
    "find_scenario": "ddarm_sim.runs.scenario",
    "simulate": "ddarm_sim.runs.simulate",
    "Launcher": "ddarm_sim.runs.launch",
    "LaunchResult": "ddarm_sim.runs.launch",
    "Tape": "ddarm_sim.analysis.tape",
    "step_metrics": "ddarm_sim.analysis.metrics",
    "tracking_metrics": "ddarm_sim.analysis.metrics",
    "StepMetrics": "ddarm_sim.analysis.metrics",
    "TrackingMetrics": "ddarm_sim.analysis.metrics",
    "bag_to_tape": "ddarm_sim.analysis.report",
    "write_report": "ddarm_sim.analysis.report",
    "read_messages": "ddarm_sim.recording.bag",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

if TYPE_CHECKING:
    from .analysis.metrics import StepMetrics, TrackingMetrics, step_metrics, tracking_metrics
    from .analysis.report import bag_to_tape, write_report
    from .analysis.tape import Tape
    from .plant.disturbance import Disturbance
    from .plant.plant import Measurement, Plant, PlantConfig
    from .recording.bag import read_messages
    from .runs.launch import Launcher, LaunchResult
    from .runs.scenario import Scenario, find_scenario, load_scenario
    from .runs.simulate import simulate
