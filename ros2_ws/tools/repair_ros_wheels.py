"""Repair the ROS 2 Jazzy wheels' exported CMake files inside this venv.

The wheels were built under /opt/python/cp311-cp311/ and their exported targets
(share/*/cmake/*.cmake) name that machine's Python and numpy include directories, so
CMake's generate step fails when a message package (ddarm_msgs) is built. This script
rewrites those paths to the running venv's ``sysconfig`` include dir and
``numpy.get_include()``, and the ament index's parent_prefix_path entries to the venv.
It writes only below ``sys.prefix`` (the venv), needs no root, and is idempotent:
a second run finds nothing to change.
"""

from __future__ import annotations

import sys
import sysconfig
from pathlib import Path

import numpy

BUILDER = "/opt/python/cp311-cp311"
BUILDER_PYTHON_INCLUDE = f"{BUILDER}/include/python3.11"
BUILDER_NUMPY_INCLUDE = f"{BUILDER}/lib/python3.11/site-packages/numpy/_core/include"


def _rewrite(path: Path, replacements: list[tuple[str, str]]) -> bool:
    text = path.read_text()
    new = text
    for old, repl in replacements:
        new = new.replace(old, repl)
    if new != text:
        path.write_text(new)
        return True
    return False


def main() -> int:
    prefix = Path(sys.prefix)
    if prefix == Path(sys.base_prefix):
        print("repair_ros_wheels: not inside a venv; refusing to touch a system Python", file=sys.stderr)
        return 2
    cmake_repl = [
        (BUILDER_PYTHON_INCLUDE, sysconfig.get_paths()["include"]),
        (BUILDER_NUMPY_INCLUDE, numpy.get_include()),
    ]
    changed = 0
    for path in sorted((prefix / "share").glob("*/cmake/*.cmake")):
        changed += _rewrite(path, cmake_repl)
    index = prefix / "share" / "ament_index" / "resource_index" / "parent_prefix_path"
    for path in sorted(index.glob("*")) if index.is_dir() else []:
        changed += _rewrite(path, [(BUILDER, str(prefix))])
    left = [p for p in (prefix / "share").glob("*/cmake/*.cmake") if BUILDER in p.read_text()]
    print(f"repair_ros_wheels: {changed} file(s) rewritten in {prefix}; {len(left)} still name {BUILDER}")
    return 1 if left else 0


if __name__ == "__main__":
    sys.exit(main())
