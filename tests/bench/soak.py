"""Soak benchmark (not a test): a long lockstep run with the RSS of every process.

    source ros2_ws/env.sh && python tests/bench/soak.py --seconds 3600 [--sample-s 10]

Launches a scenario of all six joints on slow sinusoids with full feedforward for
``--seconds`` of simulated time, samples VmRSS of every node process from /proc every
``--sample-s`` wall seconds, and at the end prints per process the first, last and
peak RSS and the growth, the plant's re-sends and tick wall p50/p99, and whether the
bag reads back (rosbags, counts equal to the MCAP statistics). Every sample is kept in
``<out>/rss.csv`` (wall s, process, MB) and plotted in ``<out>/rss.png``.
"""

from __future__ import annotations

import argparse
import tempfile
import threading
import time
from pathlib import Path

import yaml


def soak_scenario(seconds: float) -> dict:
    """All six joints on slow sinusoids with full feedforward, for ``seconds``."""
    return {
        "name": "soak",
        "description": "long lockstep run",
        "duration_s": seconds,
        "initial_position_deg": [0.0, 45.0, 0.0, -45.0, 0.0, 0.0],
        "reference": [
            {"type": "sinusoid", "joint": f"joint_{i}", "amplitude_deg": 10.0, "frequency_hz": 0.2 + 0.1 * i}
            for i in range(1, 7)
        ],
        "feedforward": {"components": "full"},
    }


def rss_kb(pid: int) -> int | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


def write_samples(work: Path, samples: dict[str, list[int]], at: dict[str, list[float]]) -> None:
    """rss.csv (every sample) and rss.png (RSS against wall time, one line per process)."""
    from ddarm_sim.analysis.figures import pyplot

    rows = ["wall_s,process,rss_mb"] + [
        f"{t:.1f},{name},{kb / 1024:.1f}" for name in sorted(samples) for t, kb in zip(at[name], samples[name])
    ]
    (work / "rss.csv").write_text("\n".join(rows) + "\n")
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for name in sorted(samples):
        ax.plot(at[name], [kb / 1024 for kb in samples[name]], label=name)
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel("RSS (MB)")
    ax.set_title("soak: resident memory of each process")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(work / "rss.png", dpi=110)
    plt.close(fig)
    print(f"samples: {work / 'rss.csv'}, plot: {work / 'rss.png'}")


def main() -> None:
    from rosbags.highlevel import AnyReader

    from ddarm_sim.recording.bag import info
    from ddarm_sim.runs.launch import Launcher
    from ddarm_sim.runs.node_params import LAYOUTS

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=3600.0, help="simulated seconds")
    ap.add_argument("--sample-s", type=float, default=10.0, help="wall seconds between RSS samples")
    ap.add_argument("--out", default=None, help="run directory to keep (default: temporary)")
    ap.add_argument("--layout", default="composed", choices=LAYOUTS, help="the graph's processes (default composed)")
    args = ap.parse_args()
    work = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="ddarm-soak-"))
    scenario = soak_scenario(args.seconds)
    work.mkdir(parents=True, exist_ok=True)
    path = work / "soak.yaml"
    path.write_text(yaml.safe_dump(scenario))
    launcher = Launcher(path, work / "run", layout=args.layout, quiet=True)
    samples: dict[str, list[int]] = {}
    sampled_at: dict[str, list[float]] = {}
    done = threading.Event()

    def sample() -> None:
        while not done.wait(args.sample_s):
            for proc in list(launcher.procs):
                kb = rss_kb(proc.pid) if proc.alive() else None
                if kb is not None:
                    samples.setdefault(proc.name, []).append(kb)
                    sampled_at.setdefault(proc.name, []).append(time.monotonic() - t0)

    t0 = time.monotonic()
    threading.Thread(target=sample, daemon=True).start()
    result = launcher.run()
    done.set()
    ended = "stopped early" if result.exit_code == 130 else f"{args.seconds:g} s simulated"
    print(f"\nsoak: {ended} after {time.monotonic() - t0:.0f} s wall, exit {result.exit_code}")
    print(f"{'process':14s} {'first MB':>9s} {'last MB':>8s} {'peak MB':>8s} {'growth MB':>9s} samples")
    for name, kbs in sorted(samples.items()):
        print(
            f"{name:14s} {kbs[0] / 1024:9.1f} {kbs[-1] / 1024:8.1f} {max(kbs) / 1024:8.1f} "
            f"{(kbs[-1] - kbs[0]) / 1024:9.1f} {len(kbs)}"
        )
    write_samples(work, samples, sampled_at)
    done = result.summary
    if done is not None:
        print(
            f"plant: {done.tick} ticks, {done.resends} re-sends, tick wall p50 {done.p50_ms} ms, p99 {done.p99_ms} ms"
        )
    stats = info(result.bag)
    with AnyReader([result.bag]) as reader:
        counts: dict[str, int] = {}
        for conn, _, _ in reader.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    same = counts == {k: c for k, (_, c) in stats.topics.items()}
    print(f"bag: {sum(counts.values())} messages read back by rosbags, counts equal to MCAP statistics: {same}")


if __name__ == "__main__":
    main()
