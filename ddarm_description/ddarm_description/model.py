"""Build a ``pinocchio.Model`` of the arm from the generated URDF.

Gravity is set from the data file along -z0 (eq. 2). An optional payload (section 2:
at most 6 kg including the gripper) is a point mass on the z6 axis at the data file's
``payload.tip_offset_m`` from the tip frame ``dh_frame_6``. The URDF is parsed once per
process (``_urdf_model``); each call returns a new model (a copy), so a caller may
change its own (the plant switches gravity off) without touching anyone else's.
The single-link inertias J_ii(q) are computed once per (arm, q, payload).
"""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import ConfigError
from .params import ArmParams, load_arm_params
from .paths import urdf_path

TIP_FRAME = "dh_frame_6"


def build_model(params: ArmParams | None = None, payload_kg: float = 0.0,
                urdf: Path | str | None = None) -> pin.Model:
    """A fresh Pinocchio model of the arm, with an optional tip payload."""
    params = params or load_arm_params()
    if not 0.0 <= payload_kg <= params.payload.max_kg:
        raise ConfigError("build_model", "payload_kg",
                          f"{payload_kg} kg outside [0, {params.payload.max_kg}] kg (section 2)")
    model = pin.Model(_urdf_model(str(urdf or urdf_path())))
    model.gravity.linear = np.array([0.0, 0.0, -params.gravity_m_s2])
    if model.nq != 6 or tuple(model.names[1:]) != params.joint_names:
        raise ConfigError(str(urdf or urdf_path()), "joints",
                          f"URDF joints {tuple(model.names[1:])} differ from the data file's")
    model.armature = np.array(params.reflected_inertia)     # r^2 J_T (eq. 13): zero for direct drive
    if payload_kg > 0.0:
        frame = model.frames[model.getFrameId(TIP_FRAME)]
        point = frame.placement.act(np.array([0.0, 0.0, params.payload.tip_offset_m]))
        model.appendBodyToJoint(frame.parentJoint,
                                pin.Inertia(payload_kg, point, np.zeros((3, 3))),
                                pin.SE3.Identity())
    return model


@lru_cache(maxsize=8)
def _urdf_model(path: str) -> pin.Model:
    """The URDF parsed (once per path and process); never handed out, only copied."""
    return pin.buildModelFromUrdf(path)


def joint_inertias(params: ArmParams, q: np.ndarray, payload_kg: float = 0.0) -> np.ndarray:
    """Diagonal of M(q): the single-link inertias J_ii at configuration q (with any
    transmission inertia r^2 J_T the params carry). A read-only array."""
    return _joint_inertias(params, tuple(np.asarray(q, dtype=float).tolist()), float(payload_kg))


@lru_cache(maxsize=256)
def _joint_inertias(params: ArmParams, q: tuple[float, ...], payload_kg: float) -> np.ndarray:
    model = build_model(params, payload_kg=payload_kg)
    out = np.diag(pin.crba(model, model.createData(), np.array(q))).copy()
    out.flags.writeable = False
    return out
