"""Where the package's data lives: the source tree when run from it, else share/.

The ament index (share/ddarm_description/) is what a colcon install provides; the
source-tree fallback lets the ROS-free core run from a checkout.
"""

from __future__ import annotations

from pathlib import Path

PACKAGE = "ddarm_description"
_SOURCE_ROOT = Path(__file__).resolve().parents[1]


def share_dir() -> Path:
    """The package's data directory (config/, urdf/)."""
    if (_SOURCE_ROOT / "config" / "ddarm_arm.yaml").is_file():
        return _SOURCE_ROOT
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory(PACKAGE))


def arm_data_path() -> Path:
    return share_dir() / "config" / "ddarm_arm.yaml"


def urdf_path() -> Path:
    return share_dir() / "urdf" / "ddarm.urdf"
