"""The guard rail of speed work (not a test): whole ``simulate`` tapes saved before a change
and compared with ``np.array_equal`` after it.

    source ros2_ws/env.sh
    python tests/bench/same_bits.py save DIR       # before the change
    python tests/bench/same_bits.py compare DIR    # after it: SAME or DIFF per run, exit 1 on a DIFF

The runs: every shipped scenario, the benchmark's six sinusoids, and variants of Fig. 13's
two joints that switch on what the shipped scenarios leave off (seeded noise, a payload,
locked joints, a disturbance, a controller of the user's for all joints and for one).
Every field of each tape is compared, NaN rows included. The graph-against-simulate
tests of ``make test`` guard that the graph gives the same bits as ``simulate``; this
guards that a change gives the same bits as before it.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

from ddarm_sim.analysis.tape import FIELDS
from ddarm_sim.runs.scenario import find_scenario, load_scenario
from ddarm_sim.runs.simulate import simulate
from ddarm_sim.testing import scenario_variant

sys.path.insert(0, str(Path(__file__).parent))
from bench_graph import scenario_file  # noqa: E402

ALL = [f"joint_{i}" for i in range(1, 7)]
#: Fig. 13's two joints with each feature the shipped scenarios leave off
VARIANTS = {
    "noisy": {"plant": {"seed": 7, "velocity_noise_sd_deg_s": [1.0] * 6, "torque_noise_sd_nm": [0.01] * 6}},
    "payload": {"plant": {"payload_kg": 2.0}},
    "locked": {"plant": {"locked_joints": ["joint_1", "joint_2", "joint_3", "joint_5"]}},
    "disturbance": {
        "disturbance": {
            "frame": "link_6",
            "force_n": [0.0, 0.0, -20.0],
            "joint_torque_nm": [1.0, 0.0, 0.0, 0.5, 0.0, 0.0],
            "start_s": 0.5,
        }
    },
    "computed_torque": {"controllers": [{"class_path": "computed_torque", "joints": ALL}]},
    "own_paper_joint_4": {"controllers": [{"class_path": "paper", "joints": ["joint_4"]}]},
}


def runs(directory: Path) -> dict[str, Path]:
    shipped = Path(find_scenario("default")).parent
    paths = {p.stem: p for p in sorted(shipped.glob("*.yaml"))}
    paths["bench"] = scenario_file(2.0, directory)
    for name, changes in VARIANTS.items():
        paths[name] = scenario_variant(directory, "two_joints_4_6_full", name, name=name, **changes)
    return paths


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mode", choices=("save", "compare"))
    ap.add_argument("directory", type=Path)
    args = ap.parse_args()
    args.directory.mkdir(parents=True, exist_ok=True)
    differ = 0
    with tempfile.TemporaryDirectory() as d:
        for name, path in runs(Path(d)).items():
            tape = simulate(load_scenario(path))
            arrays = {k: np.asarray(getattr(tape, k)) for k in FIELDS}
            saved = args.directory / f"{name}.npz"
            if args.mode == "save":
                np.savez(saved, **arrays)
                print(f"saved   {name} ({tape.num_rows} rows)", flush=True)
                continue
            if not saved.is_file():
                differ += 1
                print(f"MISSING {name}: not in {args.directory} (saved by another version of this script?)")
                continue
            with np.load(saved) as z:
                bad = [k for k in FIELDS if not np.array_equal(z[k], arrays[k], equal_nan=True)]
            differ += bool(bad)
            print(f"{'DIFF' if bad else 'SAME':7s} {name}" + (f": {', '.join(bad)}" if bad else ""), flush=True)
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
