"""``ddarm sweep SPEC.yaml``: the spec checked (every point's scenario loaded), its trials
run on Dask but those a previous run of the same sweep finished, the table, the plots
and the report written."""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path

from ddarm_description.errors import ConfigError
from ddarm_description.paths import arm_data_path
from ddarm_sim.sweeps import engine, results
from ddarm_sim.sweeps.spec import SweepSpec, Trial, load_sweep, load_trial, scenario_path, trials

#: ASSUMPTION: a trial's line in trials.jsonl and its rows in results.csv take at most
#: this much disk per joint (measured: about 0.6 kB a joint with ten metrics); a sweep
#: whose table would not fit the disk is refused before it runs
BYTES_PER_TRIAL_JOINT = 2048


@dataclass(frozen=True)
class SweepResult:
    out: Path
    trials: int  # in the sweep
    ran: int  # this time (the others were done before)
    failed: int  # in the whole table
    table: Path
    report: Path


def prepare(spec_path: Path) -> tuple[SweepSpec, str, list[Trial]]:
    """The spec, the base scenario's text and every trial, each point's scenario checked."""
    from importlib.metadata import PackageNotFoundError, version

    spec = load_sweep(spec_path)
    base = scenario_path(spec, spec_path)
    text = base.read_text()
    try:
        ddarm = version("ddarm_sim")
    except PackageNotFoundError:
        ddarm = "source"
    identity = json.dumps([engine.spec_record(spec), text, arm_data_path().read_text(), ddarm], default=str)
    every = trials(spec, identity)
    seen: set[int] = set()
    for t in every:  # refused before anything runs: a bad key or value names its point
        if t.point not in seen:
            seen.add(t.point)
            try:
                load_trial(spec, base, t)
            except ConfigError as exc:
                where = f"point {t.point} {dict(_values(spec, t))}: {exc.key}"
                raise ConfigError(str(spec_path), where, exc.reason) from None
    return spec, text, every


def _values(spec: SweepSpec, t: Trial) -> list[tuple[str, object]]:
    return [(a.name, v) for a, v in zip(spec.axes, t.values, strict=True)]


def sweep(spec_path: Path, out: Path, scheduler: str | None = None, workers: int = 2) -> SweepResult:
    spec, text, every = prepare(spec_path)
    out.mkdir(parents=True, exist_ok=True)
    need = len(every) * max(1, len(spec.joints) or 6) * BYTES_PER_TRIAL_JOINT
    free = shutil.disk_usage(out).free
    if need > free:
        raise ConfigError(str(spec_path), "<sweep>", f"its table needs about {need} bytes, {out} has {free} free")
    log = out / "trials.jsonl"
    done = engine.done_trials(log)
    todo = [t for t in every if t.key not in done]
    engine.run_sweep(spec, text, todo, log, scheduler=scheduler, workers=workers)
    records = engine.done_trials(log)
    mine = [records[t.key] for t in every if t.key in records]  # this spec's (an older spec's lines stay)
    rows = results.table(spec, mine)
    table = out / "results.csv"
    results.write_csv(rows, table)
    failed = sum(r["error"] is not None for r in mine)
    plots = results.plot(spec, rows, out)
    report = results.write_report(spec, rows, plots, out, failed)
    return SweepResult(out, len(every), len(todo), failed, table, report)
