"""What the commands' arguments are checked against: the types of the parser's
arguments (a positive number, a domain ID, joint names), writable output directories,
and the runs/ directory with its ``latest`` link."""

from __future__ import annotations

import argparse
from pathlib import Path

from ddarm_description.errors import DDArmError


def positive(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text}")
    return value


def port_number(text: str) -> int:
    value = positive_int(text)
    if value > 65535:
        raise argparse.ArgumentTypeError(f"a TCP port is 1..65535, got {text}")
    return value


def domain_id(text: str) -> int:
    """A ROS_DOMAIN_ID: an integer 0..232 (DDS maps each to UDP ports; above 232 the
    ports of Fast DDS's default mapping leave the 16-bit range)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer 0..{MAX_DOMAIN_ID}, got {text!r}") from None
    if not 0 <= value <= MAX_DOMAIN_ID:
        raise argparse.ArgumentTypeError(f"must be 0..{MAX_DOMAIN_ID}, got {value}")
    return value


#: the largest ROS_DOMAIN_ID (ROS 2's documented range, 0..232)
MAX_DOMAIN_ID = 232


def joint_list(text: str | None) -> tuple[str, ...]:
    """``joint_4,joint_6`` -> ("joint_4", "joint_6"), each a joint of the arm, once."""
    from ddarm_description.params import load_arm_params

    joints_of_arm = load_arm_params().joint_names
    joints = tuple(j.strip() for j in (text or "").split(",") if j.strip())
    unknown = [j for j in joints if j not in joints_of_arm]
    if unknown:
        raise DDArmError(
            f"--external {text}: {', '.join(unknown)} not a joint of the arm (the joints: {', '.join(joints_of_arm)})"
        )
    if len(set(joints)) != len(joints):
        raise DDArmError(f"--external {text}: a joint named twice")
    return joints


def runs_dir() -> Path:
    """Where runs go by default: runs/ in the current directory."""
    return Path.cwd() / "runs"


def mark_latest(run_dir: Path) -> None:
    """``runs/latest``: a link to the newest run directory made in runs/ (a run given its
    own --run-dir or --out elsewhere leaves it alone)."""
    run_dir = Path(run_dir)
    if run_dir.parent != runs_dir():
        return
    run_dir.mkdir(parents=True, exist_ok=True)
    latest = run_dir.parent / "latest"
    if latest.is_symlink() or not latest.exists():
        tmp = run_dir.parent / f".latest-{run_dir.name}"
        tmp.unlink(missing_ok=True)
        tmp.symlink_to(run_dir.name)
        tmp.replace(latest)  # atomic: a reader never finds no link


def check_writable(directory: Path, option: str) -> None:
    """A directory a run can create and write in, checked before anything starts (by
    making and removing a directory in its nearest existing parent)."""
    import shutil
    import tempfile

    parent = Path(directory).resolve()
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    try:
        shutil.rmtree(tempfile.mkdtemp(prefix=".ddarm-check-", dir=parent))
    except OSError as exc:
        raise DDArmError(f"{option} {directory}: cannot write there ({exc.strerror or exc})") from None
