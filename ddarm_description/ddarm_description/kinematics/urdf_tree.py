"""The URDF's tree of links and joints, and each joint's transform (ROS-free).

What a robot state publisher computes: for a joint from ``parent`` to ``child`` link,
the transform is its ``<origin>`` (xyz, then roll-pitch-yaw about fixed x, y, z) and,
for a revolute joint, the rotation by q about its ``<axis>``. The fixed joints' transforms
are constant (/tf_static); the revolute ones change with q (/tf). Read from the URDF's
XML directly, so the chain is a second formulation beside Table 1's DH chain
(kinematics.py) and Pinocchio's model: the tests check all three agree.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..paths import urdf_path


@dataclass(frozen=True)
class UrdfJoint:
    name: str
    type: str  # revolute, continuous, prismatic or fixed
    parent: str
    child: str
    origin: np.ndarray  # 4x4 parent link -> joint frame at q = 0
    axis: np.ndarray  # unit axis in the joint frame

    def transform(self, q: float = 0.0) -> np.ndarray:
        """Parent link -> child link at joint value q (ignored for a fixed joint)."""
        if self.type == "fixed":
            return self.origin
        motion = np.eye(4)
        if self.type == "prismatic":
            motion[:3, 3] = self.axis * q
        else:
            motion[:3, :3] = axis_angle(self.axis, q)
        return self.origin @ motion

    @cached_property
    def _origin_pose(self) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
        return tuple(float(v) for v in self.origin[:3, 3]), quaternion_xyzw(self.origin[:3, :3])  # type: ignore[return-value]

    def pose(self, q: float = 0.0) -> tuple[float, float, float, float, float, float, float]:
        """``transform(q)`` as /tf carries it: translation x, y, z, then the rotation's unit
        quaternion x, y, z, w (w >= 0), in closed form: the origin's quaternion times the
        rotation by q about the axis (a few float operations, where ``transform`` and
        ``quaternion_xyzw`` build and read 4x4 matrices: ~25 us a joint)."""
        (tx, ty, tz), (x, y, z, w) = self._origin_pose
        if self.type == "prismatic":
            tx, ty, tz = (float(v) for v in self.transform(q)[:3, 3])
        elif self.type != "fixed":
            s, c = math.sin(0.5 * q), math.cos(0.5 * q)
            ax, ay, az = (s * float(v) for v in self.axis)
            x, y, z, w = (
                w * ax + x * c + y * az - z * ay,
                w * ay - x * az + y * c + z * ax,
                w * az + x * ay - y * ax + z * c,
                w * c - x * ax - y * ay - z * az,
            )
            if w < 0.0:
                x, y, z, w = -x, -y, -z, -w
        return tx, ty, tz, x, y, z, w


def axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` about the unit ``axis`` (Rodrigues)."""
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def quaternion_xyzw(rotation: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method), w >= 0."""
    m = rotation
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0.0:
        s = 2.0 * np.sqrt(1.0 + trace)
        q = ((m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s)
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = (0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s)
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = ((m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s)
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = ((m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s)
    x, y, z, w = (float(v) for v in q)
    return (-x, -y, -z, -w) if w < 0 else (x, y, z, w)


def quaternion_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Rotation matrix of a unit quaternion (x, y, z, w)."""
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _attribute(element, name: str, where: str, what: str) -> str:
    """An element's attribute that the tree needs: a ConfigError naming it when missing."""
    value = element.get(name) if element is not None else None
    if value is None:
        raise ConfigError(where, what, f"has no {name}")
    return value


def _floats(text: str | None, n: int, where: str) -> np.ndarray:
    values = np.array([float(v) for v in (text or " ".join(["0"] * n)).split()])
    if values.shape != (n,):
        raise ConfigError(where, "xyz/rpy", f"expected {n} numbers, got {text!r}")
    return values


@dataclass(frozen=True)
class UrdfTree:
    root: str
    joints: tuple[UrdfJoint, ...]  # parents before children
    text: str  # the URDF itself (/robot_description)

    @classmethod
    def from_file(cls, path: Path | str | None = None) -> UrdfTree:
        path = Path(path or urdf_path())
        return cls.from_text(path.read_text(), str(path))

    @classmethod
    def from_text(cls, text: str, where: str = "<urdf>") -> UrdfTree:
        robot = ET.fromstring(text)
        joints: list[UrdfJoint] = []
        for j in robot.findall("joint"):
            origin = j.find("origin")
            xyz = _floats(origin.get("xyz") if origin is not None else None, 3, where)
            rpy = _floats(origin.get("rpy") if origin is not None else None, 3, where)
            placement = np.eye(4)
            placement[:3, :3] = rpy_matrix(*rpy)
            placement[:3, 3] = xyz
            axis_el = j.find("axis")
            axis = _floats(axis_el.get("xyz") if axis_el is not None else "1 0 0", 3, where)
            name = _attribute(j, "name", where, "joint")
            parent, child = (
                _attribute(j.find(end), "link", where, f"joint {name}.{end}") for end in ("parent", "child")
            )
            joints.append(
                UrdfJoint(
                    name,
                    _attribute(j, "type", where, f"joint {name}"),
                    parent,
                    child,
                    placement,
                    axis / np.linalg.norm(axis),
                )
            )
        children = {joint.child for joint in joints}
        links = [_attribute(link, "name", where, "link") for link in robot.findall("link")]
        roots = [link for link in links if link not in children]
        if len(roots) != 1:
            raise ConfigError(where, "links", f"expected one root link, found {roots}")
        ordered: list[UrdfJoint] = []
        frontier = [roots[0]]
        while frontier:  # breadth first: parents before children
            parent = frontier.pop(0)
            for joint in joints:
                if joint.parent == parent:
                    ordered.append(joint)
                    frontier.append(joint.child)
        return cls(roots[0], tuple(ordered), text)

    @property
    def moving(self) -> tuple[UrdfJoint, ...]:
        return tuple(j for j in self.joints if j.type != "fixed")

    @property
    def fixed(self) -> tuple[UrdfJoint, ...]:
        return tuple(j for j in self.joints if j.type == "fixed")

    def link_poses(self, q: dict[str, float]) -> dict[str, np.ndarray]:
        """World (root) pose of every link at joint values ``q`` (name -> value)."""
        poses = {self.root: np.eye(4)}
        for j in self.joints:
            poses[j.child] = poses[j.parent] @ j.transform(q.get(j.name, 0.0))
        return poses
