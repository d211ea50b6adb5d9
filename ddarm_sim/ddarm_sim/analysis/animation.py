"""The arm in 3-D: ``ddarm animate`` (GIF, or MP4 where ffmpeg is present) and the
key-frame strip of a report (PNG), drawn with matplotlib (Agg, no display).

The arm is drawn as its chain of link frames (the URDF's links, base to tip) from the
bag's /tf and /tf_static when it has them, otherwise from /joint_states through the URDF
(ddarm_description.kinematics.urdf_tree, what the state publisher computes); the reference pose,
when the bag (or tape) has a reference, is a faint ghost. Each frame shows the simulated
time.
"""

from __future__ import annotations

import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ddarm_control.ticks import stamp_ns
from ddarm_description.kinematics.urdf_tree import UrdfTree, quaternion_matrix
from ddarm_sim.analysis.figures import pyplot
from ddarm_sim.analysis.tape import Tape
from ddarm_sim.recording.bag import BagError, read_messages

#: the chain drawn, base to tip (the DH frames' links; the dh_frame_i frames sit on them)
CHAIN = ("base_link", "link_1", "link_2", "link_3", "link_4", "link_5", "link_6", "dh_frame_6")
#: a marker along the tip frame's x axis shows the wrist's roll (m)
TIP_MARKER_M = 0.12


@dataclass(frozen=True)
class ArmFrames:
    """Per frame: simulated time, the arm's chain points (len(CHAIN) + 1, 3: the last is
    the tip marker), the ghost's."""

    time_s: np.ndarray
    arm: list[np.ndarray]
    ghost: list[np.ndarray] | None


def chain_points(tree: UrdfTree, q: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
    poses = tree.link_poses(dict(zip(names, np.asarray(q, dtype=float))))
    return _with_marker([poses[link] for link in CHAIN])


def _with_marker(poses: list[np.ndarray]) -> np.ndarray:
    tip = poses[-1]
    return np.array([p[:3, 3] for p in poses] + [tip[:3, 3] + TIP_MARKER_M * tip[:3, 0]])


def _matrix(t) -> np.ndarray:
    m = np.eye(4)
    r, p = t.transform.rotation, t.transform.translation
    m[:3, :3] = quaternion_matrix(r.x, r.y, r.z, r.w)
    m[:3, 3] = (p.x, p.y, p.z)
    return m


def _tf_points(parents: dict[str, tuple[str, np.ndarray]]) -> np.ndarray | None:
    """World positions of CHAIN from parent -> (frame, transform) edges, None if the chain is incomplete."""
    out = []
    for link in CHAIN:
        pose, frame = np.eye(4), link
        while frame in parents:
            frame, step = parents[frame][0], parents[frame][1]
            pose = step @ pose
        if frame != CHAIN[0]:
            return None
        out.append(pose)
    return _with_marker(out)


def frames_from_bag(bag: Path, fps: float = 25.0, start_s: float = 0.0, end_s: float | None = None) -> ArmFrames:
    """Frames every 1/fps of simulated time from ``start_s`` to ``end_s`` (the bag's end)."""
    tree = UrdfTree.from_file()
    static: dict[str, tuple[str, np.ndarray]] = {}
    tf: list[tuple[int, dict[str, tuple[str, np.ndarray]]]] = []
    states: list[tuple[int, tuple[str, ...], np.ndarray]] = []
    references: list = []
    for topic, _, msg in read_messages(bag, {"/tf", "/tf_static", "/joint_states", "/ddarm/reference"}):
        if topic == "/tf_static":
            static.update({t.child_frame_id: (t.header.frame_id, _matrix(t)) for t in msg.transforms})
        elif topic == "/tf" and msg.transforms:
            tf.append(
                (
                    stamp_ns(msg.transforms[0].header.stamp),
                    {t.child_frame_id: (t.header.frame_id, _matrix(t)) for t in msg.transforms},
                )
            )
        elif topic == "/joint_states":
            states.append((stamp_ns(msg.header.stamp), tuple(msg.name), np.array(msg.position)))
        else:
            references.append(msg)
    use_tf = bool(tf) and _tf_points({**static, **tf[0][1]}) is not None
    stamps = np.array([s for s, _ in tf] if use_tf else [s for s, _, _ in states], dtype=np.int64)
    if stamps.size == 0:
        raise BagError(f"{bag}: no /tf (with /tf_static) and no /joint_states to animate")
    order = np.argsort(stamps, kind="stable")
    stamps = stamps[order]
    end_ns = stamps[-1] if end_s is None else min(int(end_s * 1e9), stamps[-1])
    times = np.arange(int(start_s * 1e9), end_ns + 1, int(round(1e9 / fps)), dtype=np.int64)
    if times.size == 0:
        raise BagError(f"{bag}: nothing between --start {start_s:g} s and --end {end_s} s")
    arm, ghost = [], []
    for t in times:
        i = order[max(int(np.searchsorted(stamps, t, side="right")) - 1, 0)]  # the last pose at or before t
        if use_tf:
            points = _tf_points({**static, **tf[i][1]})
            if points is None:
                raise BagError(f"{bag}: the /tf at {tf[i][0]} ns lacks a link of the arm")
            arm.append(points)
        else:
            _, names, q = states[i]
            arm.append(chain_points(tree, q, names))
        ref = _reference_at(references, t)
        if ref is not None:
            ghost.append(chain_points(tree, ref[1], ref[0]))
    return ArmFrames(times * 1e-9, arm, ghost if len(ghost) == len(arm) else None)


def _reference_at(references: list, t_ns: int):
    """(joint names, theta_r) at simulated time t_ns of the latest reference started by
    then (the first one before any has started), or None without a reference."""
    chosen = None
    for msg in references:  # in log order
        period_ns = int(round(msg.period * 1e9))
        if period_ns > 0 and msg.num_samples and (chosen is None or msg.start_tick * period_ns <= t_ns):
            chosen = msg
    if chosen is None:
        return None
    period_ns = int(round(chosen.period * 1e9))
    width = len(chosen.joint_names)
    row = min(max(t_ns // period_ns - chosen.start_tick, 0), chosen.num_samples - 1)
    return tuple(chosen.joint_names), np.asarray(chosen.position[row * width : (row + 1) * width])


def frames_from_tape(tape: Tape, times_s: np.ndarray) -> ArmFrames:
    tree = UrdfTree.from_file()
    # the nearest complete row (a bag that misses ticks leaves NaN rows in its tape)
    whole = (
        np.isfinite(tape.time_s)
        & np.isfinite(tape.true_position).all(axis=1)
        & np.isfinite(tape.reference_position).all(axis=1)
    )
    if not whole.any():
        raise ValueError("the tape has no row with the whole state and reference")
    complete = np.flatnonzero(whole)
    rows = [int(complete[np.argmin(np.abs(tape.time_s[complete] - t))]) for t in times_s]
    return ArmFrames(
        np.asarray(times_s, dtype=float),
        [chain_points(tree, tape.true_position[k], tape.joint_names) for k in rows],
        [chain_points(tree, tape.reference_position[k], tape.joint_names) for k in rows],
    )


def _limits(frames: ArmFrames) -> tuple[np.ndarray, float]:
    points = np.concatenate(frames.arm + (frames.ghost or []))
    center = (points.max(axis=0) + points.min(axis=0)) / 2
    return center, max(float(np.ptp(points, axis=0).max()) / 2, 0.3) * 1.1


def _draw(ax, frames: ArmFrames, k: int, center: np.ndarray, half: float, view: tuple[float, float]) -> None:
    ax.cla()
    if frames.ghost is not None:
        g = frames.ghost[k]
        ax.plot(g[:, 0], g[:, 1], g[:, 2], "-o", color="0.6", alpha=0.35, lw=5, ms=4, label="reference")
    a = frames.arm[k]
    ax.plot(a[:-1, 0], a[:-1, 1], a[:-1, 2], "-o", color="tab:blue", lw=5, ms=5, label="arm")
    ax.plot(a[-2:, 0], a[-2:, 1], a[-2:, 2], "-", color="tab:red", lw=3, label="tip x axis")
    ax.plot([center[0] - half, center[0] + half], [0, 0], [0, 0], color="0.85", lw=0.8)
    ax.set_xlim(center[0] - half, center[0] + half)
    ax.set_ylim(center[1] - half, center[1] + half)
    ax.set_zlim(max(center[2] - half, -0.1), max(center[2] - half, -0.1) + 2 * half)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.view_init(elev=view[1], azim=view[0])
    ax.set_title(f"t = {frames.time_s[k]:.3f} s simulated", fontsize=10)
    if k == 0 or frames.ghost is not None:
        ax.legend(loc="upper left", fontsize=8)


def animate(
    frames: ArmFrames,
    out: Path,
    fps: float = 25.0,
    view: tuple[float, float] = (45.0, 25.0),
    title: str = "DDArm",
    progress=None,
) -> Path:
    """Write the frames as a GIF (Pillow) or an MP4 (ffmpeg), with a progress bar."""
    from matplotlib.animation import FFMpegWriter, PillowWriter

    plt = pyplot()
    out = Path(out)
    if out.suffix.lower() == ".mp4":
        if shutil.which("ffmpeg") is None:
            raise BagError(f"{out}: an MP4 needs ffmpeg, which is not installed; write a .gif instead")
        writer: FFMpegWriter | PillowWriter = FFMpegWriter(fps=fps)  # type: ignore[arg-type]  # a float works
    elif out.suffix.lower() == ".gif":
        writer = PillowWriter(fps=fps)  # type: ignore[arg-type]
    else:
        raise BagError(f"{out}: the animation is a .gif (or .mp4 with ffmpeg)")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig = plt.figure(figsize=(5.5, 5.0))
    ax = fig.add_subplot(projection="3d")
    fig.suptitle(title, fontsize=11)
    center, half = _limits(frames)
    n = len(frames.arm)
    with writer.saving(fig, str(out), dpi=80):
        for k in range(n):
            _draw(ax, frames, k, center, half, view)
            writer.grab_frame()
            if progress is not None:
                progress(k + 1, n)
    plt.close(fig)
    return out


def progress_bar(k: int, n: int, stream=sys.stderr) -> None:
    width = 30
    done = int(width * k / max(n, 1))
    end = "\n" if k == n else ""
    print(f"\r[animate] [{'#' * done}{'.' * (width - done)}] frame {k}/{n}", end=end, file=stream, flush=True)


def keyframe_strip(
    tape: Tape, path: Path, title: str, count: int = 6, view: tuple[float, float] = (45.0, 25.0)
) -> Path:
    """``count`` poses of the arm evenly over the run, side by side (the report's picture)."""
    plt = pyplot()
    frames = frames_from_tape(tape, np.linspace(tape.time_s[0], tape.time_s[-1], count))
    center, half = _limits(frames)
    fig = plt.figure(figsize=(3.0 * count, 3.4))
    for k in range(count):
        ax = fig.add_subplot(1, count, k + 1, projection="3d")
        _draw(ax, frames, k, center, half, view)
        if k:
            ax.get_legend() and ax.get_legend().remove()
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=70)
    plt.close(fig)
    return path
