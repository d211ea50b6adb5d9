"""The physics of the arm, ROS-free: one module per equation group of the paper,
composed over one control period by ``Plant`` (plant.py)."""

from ddarm_sim.plant.plant import Measurement, Plant, PlantConfig, PlantState

__all__ = ["Measurement", "Plant", "PlantConfig", "PlantState"]
