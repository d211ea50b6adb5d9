"""The rows of ``ddarm reproduce``'s report (experiment, quantity, paper, DDArm, note), its
progress bar, and the runs through the node graph the experiments share."""

from __future__ import annotations

import math
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from ddarm_sim.analysis.bag_tape import bag_to_tape
from ddarm_sim.analysis.report import write_report
from ddarm_sim.analysis.tape import Tape
from ddarm_sim.runs.launch import Launcher
from ddarm_sim.runs.scenario import find_scenario, load_scenario


@dataclass
class Row:
    experiment: str
    quantity: str
    paper: float | None
    ddarm: float | None
    note: str = ""

    def cells(self) -> list[str]:
        def fmt(x) -> str:
            return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.4g}"

        ratio = (self.ddarm / self.paper) if (self.paper and self.ddarm is not None) else None
        note = self.note
        if ratio is not None and abs(ratio - 1) > 0.2 and not note:
            note = "difference > 20 %: see the README's discussion"
        return [self.experiment, self.quantity, fmt(self.paper), fmt(self.ddarm), fmt(ratio), note]


class Progress:
    def __init__(self, total: int, out=sys.stdout) -> None:
        self.total, self.done, self.out, self.t0 = total, 0, out, time.monotonic()

    def step(self, label: str) -> None:
        self.done += 1
        bar = "#" * int(30 * self.done / self.total)
        print(
            f"[reproduce] [{bar:<30s}] {self.done}/{self.total} {label} ({time.monotonic() - self.t0:.0f} s)",
            file=self.out,
            flush=True,
        )


def run_graph(name: str, out: Path, report: bool = True) -> Tape:
    """Launch a shipped scenario through the graph, record, analyse (``report``: the run's
    own report and figures beside its bag); the recorded tape."""
    path = find_scenario(name)
    run_dir = out / "runs" / name
    if run_dir.exists():  # a previous reproduce's run: replaced (a bag is never overwritten)
        shutil.rmtree(run_dir)
    # every node in one process: the fastest layout, bit-identical to the others (tested)
    result = Launcher(path, run_dir, layout="container", quiet=True, out=open("/dev/null", "w")).run()
    if result.exit_code != 0:
        raise RuntimeError(f"scenario {name}: node {result.failed_node} failed; logs in {out / 'runs' / name}")
    if result.coverage is None or not result.coverage.complete:  # a result from a bag with holes is not one
        raise RuntimeError(f"scenario {name}: {result.coverage}; logs in {out / 'runs' / name}")
    bag = result.bag
    assert bag is not None  # recorded: the launcher's default
    tape = bag_to_tape(bag)
    if report:
        from ddarm_sim.analysis.run_header import RunFacts, accepted_trajectories, header_lines
        from ddarm_sim.recording.bag import BagFile

        scenario = load_scenario(path)
        header = header_lines(scenario, RunFacts.read(run_dir), accepted_trajectories(BagFile(bag)), "ddarm launch")
        write_report(tape, bag.parent, f"DDArm run: {name}", scenario, header=header)
    return tape


#: frames per second of simulated time of the report's animations (a 3 s run: 30 frames)
ANIMATION_FPS = 10.0


def animate_run(out: Path, name: str, title: str) -> Path:
    """The arm of a launched run, from its bag's /tf, as ``<name>_arm.gif``."""
    from ddarm_sim.analysis.animation import animate, frames_from_bag

    frames = frames_from_bag(out / "runs" / name / "bag", fps=ANIMATION_FPS)
    return animate(frames, out / f"{name}_arm.gif", fps=ANIMATION_FPS, title=title)
