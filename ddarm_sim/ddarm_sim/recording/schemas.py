"""What a bag says of its types and QoS (ROS-free): each type's ``ros2msg`` schema (the
root .msg text, then each dependency after a line of 80 '=' and ``MSG: pkg/Type``, read
from the installed message files) and the ``offered_qos_profiles`` text rosbag2 writes.
See shared/reference/ROSBAG2-MCAP.md.
"""

from __future__ import annotations

import re
from pathlib import Path

import yaml

PRIMITIVES = {
    "bool",
    "byte",
    "char",
    "float32",
    "float64",
    "int8",
    "uint8",
    "int16",
    "uint16",
    "int32",
    "uint32",
    "int64",
    "uint64",
    "string",
    "wstring",
}
SEPARATOR = "=" * 80
INFINITE = {"sec": 9223372036, "nsec": 854775807}


def _share_dir(package: str) -> Path:
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory(package))


#: the parts of an action (share/<pkg>/action/<Action>.action) that are messages of
#: their own, ``<Action>_<part>``: its sections in order, and the feedback as published
ACTION_SECTIONS = ("Goal", "Result", "Feedback")


def _msg_text(type_name: str) -> str:
    """The .msg text of ``pkg/msg/Type`` or ``pkg/Type`` (share/<pkg>/msg/<Type>.msg),
    or of a part of an action (``pkg/action/<Action>_Feedback``: that section of its
    .action file; ``<Action>_FeedbackMessage``: the goal's id and its feedback, the type
    of the action's feedback topic)."""
    parts = type_name.split("/")
    pkg, name = parts[0], parts[-1]
    path = _share_dir(pkg) / "msg" / f"{name}.msg"
    action, _, part = name.rpartition("_")
    if path.exists() or not action:
        return path.read_text()
    if part == "FeedbackMessage":
        return f"unique_identifier_msgs/UUID goal_id\n{action}_Feedback feedback\n"
    text = (_share_dir(pkg) / "action" / f"{action}.action").read_text()
    sections = re.split(r"^---\s*$", text, flags=re.MULTILINE)
    if part not in ACTION_SECTIONS or len(sections) != len(ACTION_SECTIONS):
        raise FileNotFoundError(f"{type_name}: no such message or part of {action}.action")
    return sections[ACTION_SECTIONS.index(part)].strip("\n") + "\n"


def _dependencies(text: str, package: str) -> list[str]:
    """Field types of a .msg text that are messages, as pkg/Type, in field order."""
    deps = []
    for line in text.splitlines():
        parts = line.split("#", 1)[0].split()
        if len(parts) < 2 or "=" in parts[1]:  # blank, comment or constant
            continue
        base = re.sub(r"(\[.*\]|<=\d+)$", "", parts[0])
        if base in PRIMITIVES or re.sub(r"<=\d+$", "", base) in PRIMITIVES:
            continue
        deps.append(base if "/" in base else f"{package}/{base}")
    return deps


def message_definition(type_name: str) -> str:
    """The ros2msg schema text for e.g. ``sensor_msgs/msg/JointState``."""
    pkg = type_name.split("/")[0]
    root = _msg_text(type_name)
    seen: list[str] = []

    def visit(dep: str) -> None:
        if dep in seen:
            return
        seen.append(dep)
        dpkg, dname = dep.split("/")
        for sub in _dependencies(_msg_text(f"{dpkg}/msg/{dname}"), dpkg):
            visit(sub)

    for dep in _dependencies(root, pkg):
        visit(dep)
    text = root
    for dep in seen:
        dpkg, dname = dep.split("/")
        # a part of an action is named in its action's namespace (rosbags resolves it there)
        named = dep if (_share_dir(dpkg) / "msg" / f"{dname}.msg").exists() else f"{dpkg}/action/{dname}"
        text += f"\n{SEPARATOR}\nMSG: {named}\n" + _msg_text(f"{dpkg}/msg/{dname}")
    return text


def qos_profiles_yaml(profiles: list[dict]) -> str:
    """offered_qos_profiles as rosbag2 writes it (version 9: string enums)."""
    return yaml.safe_dump(profiles, sort_keys=False, default_flow_style=False)


def qos_dict(reliability: str, durability: str, history: str = "unknown", depth: int = 0) -> dict:
    return {
        "history": history,
        "depth": depth,
        "reliability": reliability,
        "durability": durability,
        "deadline": dict(INFINITE),
        "lifespan": dict(INFINITE),
        "liveliness": "automatic",
        "liveliness_lease_duration": dict(INFINITE),
        "avoid_ros_namespace_conventions": False,
    }
