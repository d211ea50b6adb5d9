"""The compiled core (ddarm_core.PlantCore) of a ``Plant``: built from the numbers the
Python formulation derived (the compiled core derives none of its own) and the model
itself (Pinocchio's archive of it). It reads the plant's derived arrays directly: it is
the plant's other half, not a user of its interface."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

import ddarm_core

if TYPE_CHECKING:
    from ddarm_sim.plant.plant import Plant


def compiled_core(plant: Plant, position_noise: np.ndarray | None, velocity_noise: np.ndarray | None):
    """The compiled core of a plant, given the numbers the Python formulation derived (it
    derives none of its own) and the model itself (Pinocchio's archive of it)."""
    drive, enc, cfg = plant.drive, plant.encoders, plant.config
    spec = ddarm_core.PlantSpec()
    spec.rk4 = cfg.scheme == "rk4"
    spec.substeps = cfg.substeps
    spec.friction_arc = plant._friction_arc
    spec.kstar, spec.c, spec.u_limit, spec.tau_limit = drive.kstar, drive.c, drive.u_limit, drive.tau_limit
    spec.joint_of_motor = [int(j) for j in drive._joint_of_motor]
    spec.kt, spec.ka, spec.r, spec.l, spec.emf_kt = drive._kt, drive._ka, drive._r, drive._l, drive._emf_kt
    spec.emf_kt_first = drive._emf_kt_first
    spec.electrical_state = bool(drive.electrical_state)
    spec.b, spec.free_fc = plant._b, plant._free_fc
    spec.upper, spec.lower, spec.k_stop, spec.b_stop = plant._upper, plant._lower, plant._k_stop, plant._b_stop
    spec.end_stops, spec.coulomb, spec.free_joints = cfg.end_stops, plant._coulomb, plant._free
    spec.position_step, spec.velocity_quantum = enc.position_step, enc.velocity_quantum
    spec.levels, spec.full_scale, spec.quantize_velocity = enc.levels, enc.full_scale, enc.quantize_velocity
    s = plant.state
    return ddarm_core.PlantCore(
        plant.dynamics.model.saveToString(),
        spec,
        s.q,
        s.v,
        drive.motor_current,
        position_noise,
        velocity_noise,
    )
