"""Validation of references at the edge (pure): a list of reasons, empty when good.

Two stages. ``validate_points`` checks a user's waypoints as sent: non-finite values,
joint names (missing, unknown, duplicated; another order is accepted and reordered),
array lengths, times strictly increasing, empty or oversized trajectories, positions,
given speeds and given accelerations' torques at the waypoints. ``check_reference``
then checks the reference that will actually be sent, sampled at every tick after
interpolation, whatever fields the user gave: positions within the movable ranges,
speeds within the speed limits (5.3) and the torque the full feedforward needs (eq. 18:
RNEA with friction) within the peak torques. Each limit is reported once per joint, at
its peak, with the value and the time. A reference beyond a limit is REFUSED, not
clipped: a clipped reference would silently differ from what the user asked for.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ddarm_description.params import ArmParams

MAX_POINTS = 100_000
#: the largest serialized trajectory_msgs/JointTrajectory MAX_POINTS points of six
#: joints make (positions, velocities, accelerations, efforts: 4 x (4 + 6 x 8) bytes,
#: a Duration 8, per point) plus 64 KiB for header and names. A larger message is
#: refused unread: deserializing 10^6 points takes rclpy 10 s and 1 GB.
MAX_TRAJECTORY_BYTES = MAX_POINTS * (4 * (4 + 6 * 8) + 8) + 65536


def oversized_trajectory(size_bytes: int) -> str:
    """'' when a serialized trajectory of this size may hold MAX_POINTS points, else why not."""
    if size_bytes <= MAX_TRAJECTORY_BYTES:
        return ""
    return (
        f"a message of {size_bytes / 1e6:.1f} MB: more than the {MAX_POINTS} accepted points "
        f"can fill ({MAX_TRAJECTORY_BYTES / 1e6:.1f} MB); refused unread"
    )


@dataclass(frozen=True)
class TrajectoryArrays:
    """A trajectory as arrays in the arm's joint order (after ``reorder``)."""

    times_s: np.ndarray  # (n,)
    positions: np.ndarray  # (n, 6)
    velocities: np.ndarray | None  # (n, 6) or None
    accelerations: np.ndarray | None


def reorder(names: list[str], params: ArmParams) -> tuple[list[int] | None, list[str]]:
    """Column order that maps message columns to joint_1..6, or (None, reasons)."""
    reasons = []
    known = list(params.joint_names)
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        reasons.append(f"duplicated joint names {dup}")
    unknown = [n for n in names if n not in known]
    if unknown:
        reasons.append(f"unknown joint names {unknown} (known: {known})")
    missing = [n for n in known if n not in names]
    if missing:
        reasons.append(f"missing joints {missing}")
    if reasons:
        return None, reasons
    return [names.index(n) for n in known], []


def validate_points(
    names: list[str], times: list[float], points: list[dict[str, list[float]]], params: ArmParams, torque_fn=None
) -> tuple[TrajectoryArrays | None, list[str]]:
    """Validate raw waypoints (each a dict of positions/velocities/accelerations lists)."""
    if len(points) == 0:
        return None, ["empty trajectory: no points"]
    if len(points) > MAX_POINTS:
        return None, [f"{len(points)} points: more than the {MAX_POINTS} accepted"]
    order, reasons = reorder(list(names), params)
    if order is None:
        return None, reasons
    n_cols = len(names)
    arrays: dict[str, np.ndarray | None] = {}
    for field_name in ("positions", "velocities", "accelerations"):
        rows = [p.get(field_name, []) for p in points]
        lengths = {len(r) for r in rows}
        if field_name == "positions" and lengths != {n_cols}:
            return None, [f"positions: every point needs {n_cols} values, got lengths {sorted(lengths)}"]
        if lengths == {0}:
            arrays[field_name] = None
            continue
        if lengths != {n_cols}:
            return None, [f"{field_name}: every point needs 0 or {n_cols} values, got lengths {sorted(lengths)}"]
        arrays[field_name] = np.array(rows, dtype=float)[:, order]
    positions = arrays["positions"]
    assert positions is not None  # every point has them (checked above)
    trajectory = TrajectoryArrays(
        np.asarray(times, dtype=float), positions, arrays["velocities"], arrays["accelerations"]
    )
    reasons = validate_arrays(trajectory, params, torque_fn)
    return (None, reasons) if reasons else (trajectory, [])


def validate_arrays(traj: TrajectoryArrays, params: ArmParams, torque_fn=None) -> list[str]:
    reasons: list[str] = []
    for label, arr in (
        ("time_from_start", traj.times_s),
        ("positions", traj.positions),
        ("velocities", traj.velocities),
        ("accelerations", traj.accelerations),
    ):
        if arr is not None and not np.all(np.isfinite(arr)):
            reasons.append(f"{label}: NaN or infinite values")
    if reasons:
        return reasons
    if traj.velocities is not None and np.any(traj.velocities[-1] != 0):
        j = int(np.flatnonzero(traj.velocities[-1] != 0)[0])
        reasons.append(
            f"the last point's velocity must be zero ({params.joint_names[j]}: "
            f"{np.degrees(traj.velocities[-1, j]):.3g} deg/s): the reference holds that point after it, "
            f"as joint_trajectory_controller does"
        )
    if traj.accelerations is not None and traj.velocities is None:
        reasons.append(
            "accelerations without velocities: a point gives positions, positions and velocities, or all three"
        )
    if traj.times_s.size and np.any(np.diff(traj.times_s) <= 0):
        k = int(np.argmax(np.diff(traj.times_s) <= 0)) + 1
        reasons.append(f"time_from_start not strictly increasing at point {k}")
    if traj.times_s.size and traj.times_s[0] < 0:
        reasons.append("time_from_start is negative")
    names = params.joint_names
    low, high = np.array(params.lower), np.array(params.upper)
    bad = np.argwhere((traj.positions < low) | (traj.positions > high))
    if bad.size:
        k, j = bad[0]
        reasons.append(
            f"point {k}: {names[j]} position {np.degrees(traj.positions[k, j]):.2f} deg "
            f"outside [{np.degrees(low[j]):.1f}, {np.degrees(high[j]):.1f}] deg"
        )
    if traj.velocities is not None:
        bad = np.argwhere(np.abs(traj.velocities) > np.array(params.speed_limit))
        if bad.size:
            k, j = bad[0]
            reasons.append(
                f"point {k}: {names[j]} speed {np.degrees(traj.velocities[k, j]):.1f} deg/s "
                f"beyond the {params.joints[j].speed_limit_deg_s:g} deg/s limit (5.3)"
            )
    if traj.accelerations is not None and torque_fn is not None and not reasons:
        vel = traj.velocities if traj.velocities is not None else np.zeros_like(traj.positions)
        step = max(1, len(traj.times_s) // 2000)  # bound the cost on long trajectories
        for k in range(0, len(traj.times_s), step):
            tau = torque_fn(traj.positions[k], vel[k], traj.accelerations[k])
            over = np.flatnonzero(np.abs(tau) > np.array(params.peak_torque))
            if over.size:
                j = over[0]
                reasons.append(
                    f"point {k}: {names[j]} needs {tau[j]:.1f} N m, beyond its "
                    f"{params.peak_torque[j]:g} N m peak torque"
                )
                break
    return reasons


#: above this many samples the torque check evaluates every k-th sample plus, for each
#: joint, the samples of peak speed and peak acceleration (bounds the cost of long runs)
MAX_TORQUE_SAMPLES = 200_000


class ReferenceCheck:
    """``check_reference`` over a reference given window by window (``add`` each, in
    order), in one pass and bounded memory: a run of hours is checked without sampling it
    whole. Each limit is kept at its peak over every window seen (the first sample of an
    equal peak, as one window would give). ``total_rows``: the reference's length, which
    sets the torque check's subsampling (every k-th row of the whole, plus each window's
    rows of peak speed and acceleration)."""

    def __init__(self, params: ArmParams, torques=None, total_rows: int = 0) -> None:
        self.params = params
        self.torques = torques
        self.stride = total_rows // MAX_TORQUE_SAMPLES + 1 if total_rows > MAX_TORQUE_SAMPLES else 1
        self.rows_seen = 0
        self.not_finite: set[str] = set()
        self.peaks: dict[str, list[tuple[float, float, float]]] = {}  # kind -> per joint (key, value, time)

    def _keep(self, kind: str, key: np.ndarray, value: np.ndarray, times_s: np.ndarray) -> None:
        """Per joint, the largest ``key`` seen so far, with ``value`` and time there."""
        best = self.peaks.setdefault(kind, [(-np.inf, 0.0, 0.0)] * key.shape[1])
        at = np.argmax(key, axis=0)
        for j, k in enumerate(at):
            if key[k, j] > best[j][0]:
                best[j] = (float(key[k, j]), float(value[k, j]), float(times_s[k]))

    def add(
        self, times_s: np.ndarray, position: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray | None
    ) -> None:
        first = self.rows_seen
        self.rows_seen += position.shape[0]
        arrays = [("position", position), ("velocity", velocity)] + (
            [("acceleration", acceleration)] if acceleration is not None else []
        )
        bad = {label for label, a in arrays if not np.all(np.isfinite(a))}
        if bad or self.not_finite:
            self.not_finite |= bad
            return
        low, high = np.array(self.params.lower), np.array(self.params.upper)
        self._keep("range", np.maximum(position - high, low - position), position, times_s)
        speed = np.abs(velocity)
        self._keep("speed", speed, speed, times_s)
        if self.torques is None or acceleration is None:
            return
        if self.stride > 1:
            rows = np.unique(
                np.concatenate(
                    [
                        np.arange(-first % self.stride, position.shape[0], self.stride),
                        np.argmax(speed, axis=0),
                        np.argmax(np.abs(acceleration), axis=0),
                    ]
                )
            )
        else:
            rows = np.arange(position.shape[0])
        tau = np.abs(np.asarray(self.torques(position[rows], velocity[rows], acceleration[rows])))
        self._keep("torque", tau, tau, times_s[rows])

    def reasons(self) -> list[str]:
        if self.not_finite:
            order = [label for label in ("position", "velocity", "acceleration") if label in self.not_finite]
            return [f"{', '.join(order)}: NaN or infinite values"]
        names, params = self.params.joint_names, self.params
        low, high = np.degrees(params.lower), np.degrees(params.upper)
        reasons = [
            f"{names[j]} reaches {np.degrees(q):.2f} deg at t = {t:.3f} s, "
            f"outside its range [{low[j]:.1f}, {high[j]:.1f}] deg"
            for j, (excess, q, t) in enumerate(self.peaks.get("range", []))
            if excess > 0
        ]
        limit = np.array(params.speed_limit)
        reasons += [
            f"{names[j]} speed peaks at {np.degrees(v):.1f} deg/s at t = {t:.3f} s, "
            f"beyond its {params.joints[j].speed_limit_deg_s:g} deg/s limit (5.3)"
            for j, (v, _, t) in enumerate(self.peaks.get("speed", []))
            if v > limit[j] * (1 + 1e-9)
        ]
        if reasons:
            return reasons
        peak = np.array(params.peak_torque)
        return [
            f"{names[j]} needs {tau:.1f} N m at t = {t:.3f} s, beyond its {peak[j]:g} N m peak torque"
            for j, (tau, _, t) in enumerate(self.peaks.get("torque", []))
            if tau > peak[j]
        ]


def check_reference(
    times_s: np.ndarray,
    position: np.ndarray,
    velocity: np.ndarray,
    acceleration: np.ndarray | None,
    params: ArmParams,
    torques=None,
) -> list[str]:
    """Every limit on a sampled reference (n x 6 arrays at the times ``times_s``).

    ``torques(q, qd, qdd)`` gives the (m x 6) torques of m samples (``Feedforward.torques``
    with the full model); None: no torque check. (One window of ``ReferenceCheck``.)
    """
    check = ReferenceCheck(params, torques, position.shape[0])
    check.add(times_s, position, velocity, acceleration)
    return check.reasons()
