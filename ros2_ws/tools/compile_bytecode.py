"""Write the bytecode (``__pycache__/*.pyc``) of every module DDArm's packages import,
theirs and the venv's, whatever ``PYTHONDONTWRITEBYTECODE`` says.

The venv is installed with ``pip --no-compile`` (Makefile: compiling all of it took a
third of the install), so Python compiles a module on its first import and writes its
``.pyc`` then, unless ``PYTHONDONTWRITEBYTECODE`` is set (many container images set it):
then every process compiles numpy, scipy, rclpy and the rest again each time it starts,
about 1.3 s more of CPU a node start (the container node: 2.7 s against 1.4 s), times
eleven in `--layout separate`. Run by `make build`, after the workspace is built."""

from __future__ import annotations

import sys

sys.dont_write_bytecode = False  # before any import below: this run writes what it imports

import importlib  # noqa: E402
import pkgutil  # noqa: E402
import time  # noqa: E402

PACKAGES = ("ddarm_description", "ddarm_core", "ddarm_control", "ddarm_sim")


def import_all() -> tuple[int, list[str]]:
    """Import every module of DDArm's packages (their tests aside), and run what a node
    imports only when it starts (scipy.interpolate, through the trajectories' warm-up).
    Returns how many imported, and what failed and why: a warm-up never fails a build
    (the module then compiles at its import, as without this tool)."""
    count, failed = 0, []
    for name in PACKAGES:
        try:
            package = importlib.import_module(name)
        except Exception as exc:
            failed.append(f"{name}: {exc!r}")
            continue
        for info in pkgutil.walk_packages(package.__path__, prefix=f"{name}.", onerror=failed.append):
            if ".test" in info.name or info.name.endswith("__main__"):
                continue
            try:
                importlib.import_module(info.name)
                count += 1
            except Exception as exc:
                failed.append(f"{info.name}: {exc!r}")
    try:
        from ddarm_control.trajectories.waypoints import warm_up

        warm_up()
    except Exception as exc:
        failed.append(f"the trajectories' warm-up: {exc!r}")
    return count, failed


if __name__ == "__main__":
    start = time.monotonic()
    n, failed = import_all()
    print(
        f"bytecode written for {n} DDArm modules and all they import "
        f"({len(sys.modules)} modules, {time.monotonic() - start:.1f} s)"
    )
    for line in failed:
        print(f"  not imported, so not compiled: {line}")
