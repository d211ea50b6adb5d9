"""Print each named ROS package that no prefix on AMENT_PREFIX_PATH provides, except this
workspace's own install/ (which may hold DDArm's build of it): the Makefile builds
ros2_ws/compat/<package> for those only."""

from __future__ import annotations

import os
import sys
from pathlib import Path

WORKSPACE_INSTALL = (Path(__file__).resolve().parents[1] / "install").resolve()


def provided(package: str) -> bool:
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        path = Path(prefix).resolve()
        if path == WORKSPACE_INSTALL or WORKSPACE_INSTALL in path.parents:
            continue
        if (path / "share" / "ament_index" / "resource_index" / "packages" / package).is_file():
            return True
    return False


if __name__ == "__main__":
    for name in sys.argv[1:]:
        if not provided(name):
            print(name)
