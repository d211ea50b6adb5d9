"""The CMU Direct-Drive Arm's data (the one data file), its URDF and its Pinocchio model."""

from __future__ import annotations

from typing import TYPE_CHECKING

from .lazy import lazy_exports

_EXPORTS = {
    "ArmParams": "ddarm_description.params",
    "load_arm_params": "ddarm_description.params",
    "Arm": "ddarm_description.model",
    "build_model": "ddarm_description.model",
    "joint_inertias": "ddarm_description.model",
    "select_arm": "ddarm_description.indirect_drive",
    "load_arm": "ddarm_description.indirect_drive",
    "ConfigError": "ddarm_description.errors",
    "DDArmError": "ddarm_description.errors",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

if TYPE_CHECKING:
    from .errors import ConfigError, DDArmError
    from .indirect_drive import load_arm, select_arm
    from .model import Arm, build_model, joint_inertias
    from .params import ArmParams, load_arm_params
