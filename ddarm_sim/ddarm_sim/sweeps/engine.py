"""A sweep's trials on Dask (distributed): a LocalCluster of single-threaded worker
processes on this machine by default, or an existing cluster by its scheduler's address
(its workers with DDArm installed, the same version and data file: the trial keys say
which).

Each trial is one task (``run_trial``: the base scenario's text with the trial's
``--set`` changes, ``ddarm simulate``, the report's metrics). A worker killed mid-task
costs nothing but time: the scheduler runs the task again elsewhere. A trial that raises
is recorded as failed with its error and the sweep goes on. Each finished trial is
appended to ``trials.jsonl`` at once, so a sweep restarted with the same spec runs only
the trials that have no line there. The table (results.py) is ordered by point and
trial, whatever order the workers finish in.

Why Dask: a sweep is a bag of independent tasks of seconds each, the case Dask's
scheduler handles with retries on lost workers, a dashboard and one address for a
cluster (``dask scheduler`` and ``dask worker``, or a Kubernetes/SLURM deployment),
with no service to run for one machine; Ray would do as well with a heavier install
(hundreds of MB) and its own object store; a ProcessPoolExecutor stops at one machine and
loses a task to a killed worker (BrokenProcessPool).
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

from ddarm_description.errors import ConfigError
from ddarm_sim.sweeps.spec import SweepSpec, Trial

#: how long a scheduler given by its address may take to answer before the sweep is refused
CONNECT_TIMEOUT_S = 10.0


def run_trial(spec: SweepSpec, scenario_text: str, trial: Trial) -> dict[str, Any]:
    """One trial, in a worker: {"key", "point", "trial", "seed", "values", "rows", "error"}
    (rows: one per joint, its metrics; error: None, or the exception's text)."""
    out: dict[str, Any] = {
        "key": trial.key,
        "point": trial.point,
        "trial": trial.trial,
        "seed": trial.seed,
        "values": list(trial.values),
        "rows": [],
        "error": None,
    }
    try:
        out["rows"] = _metrics(spec, scenario_text, trial)
    except Exception as exc:  # a failed point is a result: the sweep goes on
        out["error"] = f"{type(exc).__name__}: {exc}"
    return out


def _metrics(spec: SweepSpec, scenario_text: str, trial: Trial) -> list[dict[str, Any]]:
    from ddarm_sim.analysis.report import report_rows
    from ddarm_sim.analysis.tape import Tape
    from ddarm_sim.runs.scenario import load_scenario
    from ddarm_sim.runs.simulate import simulate

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "scenario.yaml"
        path.write_text(scenario_text)
        scenario = load_scenario(path, overrides=trial.overrides(spec))
    tape = simulate(scenario)  # the whole tape in memory (a run too long for it is refused)
    assert isinstance(tape, Tape)
    extra: dict[str, dict[str, float]] = {}
    if spec.metric_function:
        extra = _function(spec.metric_function)(tape, scenario)
    rows = []
    for joint, metrics in report_rows(tape, scenario):
        if spec.joints and joint not in spec.joints:
            continue
        row: dict[str, Any] = {"joint": joint}
        row.update({m: metrics.get(m) for m in spec.metrics})
        row.update(extra.get(joint, {}))
        rows.append(row)
    return rows


def _function(path: str) -> Callable:
    import importlib

    module, _, name = path.partition(":")
    return getattr(importlib.import_module(module), name)


def done_trials(log: Path) -> dict[str, dict]:
    """The trials already in ``trials.jsonl`` (a line cut short by a killed sweep is left
    out: it runs again)."""
    done = {}
    if log.is_file():
        for line in log.read_text().splitlines():
            try:
                record = json.loads(line)
            except json.JSONDecodeError:
                continue
            done[record["key"]] = record
    return done


def connect(scheduler: str | None, workers: int):
    """A Dask client: of a new LocalCluster (``workers`` single-threaded processes) or
    of the scheduler at ``scheduler``; ConfigError when that one does not answer."""
    from dask.distributed import Client, LocalCluster

    if scheduler is None:
        cluster = LocalCluster(  # on the loopback, its dashboard too (a free port)
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address="127.0.0.1:0",
            silence_logs=40,
        )
        return Client(cluster)
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ConfigError(scheduler, "--scheduler", f"no Dask scheduler answers there: {exc}") from None


def run_sweep(
    spec: SweepSpec,
    scenario_text: str,
    todo: list[Trial],
    log: Path,
    scheduler: str | None = None,
    workers: int = 2,
    show: Callable[[str], None] = lambda line: print(line, file=sys.stderr, flush=True),
) -> int:
    """Run ``todo`` on Dask, each result appended to ``log`` as it comes; the number failed."""
    from dask.distributed import as_completed

    if not todo:
        return 0
    client = connect(scheduler, workers)
    show(
        f"[sweep] {len(todo)} trials on {scheduler or f'{workers} local workers'}; Dask dashboard {client.dashboard_link}"
    )
    failed = 0
    try:
        futures = [client.submit(run_trial, spec, scenario_text, t, key=f"ddarm-trial-{t.key}") for t in todo]
        t0, shown = time.monotonic(), 0.0
        if log.is_file() and not log.read_bytes().endswith(b"\n") and log.stat().st_size:
            with log.open("a") as out:
                out.write("\n")  # a line cut short by a killed sweep stays alone (and is run again)
        with log.open("a") as out:
            for k, future in enumerate(as_completed(futures), start=1):
                record = future.result()
                out.write(json.dumps(record) + "\n")
                out.flush()
                if record["error"] is not None:
                    failed += 1
                    show(f"[sweep] point {record['point']} trial {record['trial']} failed: {record['error']}")
                now = time.monotonic()
                if now - shown > 1.0 or k == len(todo):
                    left = (now - t0) / k * (len(todo) - k)
                    show(f"[sweep] {k}/{len(todo)} done, {failed} failed, about {left:.0f} s left")
                    shown = now
    finally:
        cluster = client.cluster
        client.close()
        if cluster is not None:
            cluster.close()
    return failed


def spec_record(spec: SweepSpec) -> dict:
    """The spec as plain data (for the identity of its trials)."""
    return asdict(spec)
