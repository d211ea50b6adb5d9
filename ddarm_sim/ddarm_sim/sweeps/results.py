"""A sweep's results: ``results.csv`` (one row per trial and joint: the axis values, the
point, the trial, its seed, the metrics, the error of a failed trial), ordered by point,
trial and joint whatever order the trials finished in; a plot per metric against each
axis (mean and spread over the trials, per joint); ``report.md``."""

from __future__ import annotations

import csv
import io
import math
import re
from collections import defaultdict
from pathlib import Path
from typing import Any

from ddarm_sim.sweeps.spec import SweepSpec


def table(spec: SweepSpec, records: list[dict]) -> list[dict[str, Any]]:
    """The rows of results.csv, in order."""
    rows = []
    for r in sorted(records, key=lambda r: (r["point"], r["trial"])):
        base = {a.name: v for a, v in zip(spec.axes, r["values"], strict=True)}
        base.update(point=r["point"], trial=r["trial"], seed=r["seed"])
        if r["error"] is not None:
            rows.append({**base, "joint": "", "error": r["error"]})
        for metrics in r["rows"]:
            rows.append({**base, **metrics, "error": ""})
    return rows


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    columns: list[str] = []
    for row in rows:
        columns += [c for c in row if c not in columns]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({c: _cell(row.get(c)) for c in columns})
    path.write_text(buf.getvalue())


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)  # every bit: a table compares exactly
    return str(value)


def _numbers(rows: list[dict], spec: SweepSpec, metric: str, axis: str) -> dict[str, dict[Any, list[float]]]:
    """joint -> axis value -> the metric's values over trials (and other axes)."""
    out: dict[str, dict[Any, list[float]]] = defaultdict(lambda: defaultdict(list))
    for row in rows:
        value = row.get(metric)
        if row["joint"] and isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value):
            out[row["joint"]][row[axis]].append(float(value))
    return out


def plot(spec: SweepSpec, rows: list[dict], out_dir: Path) -> list[Path]:
    """Each metric against each numeric axis: the mean over the other axes and the trials,
    with their spread (min to max), one line per joint."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for axis in spec.axes:
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in axis.points()):
            continue
        for metric in spec.metrics:
            data = _numbers(rows, spec, metric, axis.name)
            if not data:
                continue
            fig, ax = plt.subplots(figsize=(6, 4))
            for joint, by_value in sorted(data.items()):
                xs = sorted(by_value)
                means = [sum(by_value[x]) / len(by_value[x]) for x in xs]
                ax.plot(xs, means, marker="o", label=joint)
                ax.fill_between(xs, [min(by_value[x]) for x in xs], [max(by_value[x]) for x in xs], alpha=0.2)
            ax.set_xlabel(axis.name)
            ax.set_ylabel(metric)
            ax.set_title(f"{spec.name}: {metric}")
            ax.grid(True, alpha=0.3)
            ax.legend()
            path = out_dir / f"{metric}_vs_{re.sub(r'[^0-9A-Za-z]+', '_', axis.name).strip('_')}.png"
            fig.tight_layout()
            fig.savefig(path, dpi=100)
            plt.close(fig)
            paths.append(path)
    numeric = [a for a in spec.axes if all(_is_number(v) for v in a.points())]
    if spec.combine == "product" and len(numeric) >= 2:
        paths += _heat_maps(spec, rows, numeric[0].name, numeric[1].name, out_dir, plt)
    return paths


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _heat_maps(spec: SweepSpec, rows: list[dict], x: str, y: str, out_dir: Path, plt) -> list[Path]:
    """Each metric of each joint over the first two numeric axes of a product sweep: the
    mean over the trials and any other axes, a cell per pair of values."""
    paths = []
    joints = sorted({r["joint"] for r in rows if r["joint"]})
    xs, ys = sorted({r[x] for r in rows}), sorted({r[y] for r in rows})
    for metric in spec.metrics:
        for joint in joints:
            cells: dict[tuple, list[float]] = defaultdict(list)
            for r in rows:
                v = r.get(metric)
                if r["joint"] == joint and isinstance(v, (int, float)) and _is_number(v) and math.isfinite(v):
                    cells[(r[x], r[y])].append(float(v))
            if not cells:
                continue
            grid = [[sum(c) / len(c) if (c := cells.get((a, b))) else math.nan for a in xs] for b in ys]
            fig, ax = plt.subplots(figsize=(6, 4.5))
            image = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
            ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs])
            ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys])
            ax.set_xlabel(x)
            ax.set_ylabel(y)
            ax.set_title(f"{spec.name}: {joint} {metric} (mean)")
            fig.colorbar(image, ax=ax, label=metric)
            fig.tight_layout()
            path = out_dir / f"{metric}_{joint}_map.png"
            fig.savefig(path, dpi=100)
            plt.close(fig)
            paths.append(path)
    return paths


def write_report(spec: SweepSpec, rows: list[dict], plots: list[Path], out_dir: Path, failed: int) -> Path:
    lines = [f"# Sweep {spec.name}", ""]
    if spec.description:
        lines += [spec.description, ""]
    points = len({r["point"] for r in rows})
    lines += [
        f"Base scenario `{spec.scenario}`; axes {', '.join(f'`{a.name}`' for a in spec.axes)} ({spec.combine}); "
        f"{points} points x {spec.trials} trials; {failed} failed. Every row: `results.csv`.",
        "",
        "| " + " | ".join([*(a.name for a in spec.axes), "joint", *(f"{m} (mean)" for m in spec.metrics)]) + " |",
        "|" + "---|" * (len(spec.axes) + 1 + len(spec.metrics)),
    ]
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for row in rows:
        if row["joint"]:
            groups[(row["point"], row["joint"])].append(row)
    for (_, joint), group in sorted(groups.items()):
        cells = [str(group[0][a.name]) for a in spec.axes] + [joint]
        for m in spec.metrics:
            values = [r[m] for r in group if isinstance(r.get(m), (int, float)) and not isinstance(r.get(m), bool)]
            cells.append(f"{sum(values) / len(values):.4g}" if values else "-")
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", *(f"![{p.stem}]({p.name})" for p in plots), ""]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines))
    return path
