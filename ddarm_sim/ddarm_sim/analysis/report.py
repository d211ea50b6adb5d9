"""``ddarm analyze``: a bag (read without ROS) -> Tape -> metrics, figures, report.

The bag is decoded with the mcap + mcap_ros2 readers only (no rclpy), rows indexed
by the header stamps (tick k = stamp / period). The Markdown report and the PNG
figures go beside the bag (its parent directory).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ddarm_description.errors import DDArmError
from ddarm_sim.analysis import tape as tapes
from ddarm_sim.analysis.bag_tape import bag_to_tape
from ddarm_sim.analysis.metrics import MetricsError, moving_joints, saturation_time_s, step_metrics, tracking_metrics
from ddarm_sim.analysis.tape import Tape
from ddarm_sim.recording.bag import BagFile


def report_rows(tape: Tape, scenario=None) -> list[tuple[str, dict]]:
    """Per moving joint: step metrics (for step references) or tracking metrics."""
    out = []
    for j in moving_joints(tape):
        r = tape.reference_position[:, j]
        jumps = np.flatnonzero(np.abs(np.diff(r)) > 1e-6 * (1 + np.abs(r[:-1])))
        smooth = np.abs(tape.reference_velocity[:, j]).max() > 0
        m: dict[str, float | bool] = {}
        sm = None
        if not smooth and jumps.size:
            try:
                sm = step_metrics(tape, j, start_s=float(tape.time_s[jumps[0] + 1]))
            except MetricsError:  # the reference steps back to where the response began
                sm = None
        if sm is not None:
            m.update(
                settled=sm.settled,
                target_deg=math.degrees(sm.target_rad),
                final_deg=math.degrees(sm.final_rad),
                delay_time_ms=sm.delay_time_s * 1e3,
                rise_time_ms=sm.rise_time_s * 1e3,
                settling_time_ms=sm.settling_time_s * 1e3,
                overshoot_pct=sm.overshoot_fraction * 100,
                overshoot_past_target_pct=sm.overshoot_past_target_fraction * 100,
                steady_state_error_deg=math.degrees(sm.steady_state_error_rad),
            )
        freq = _sinusoid_frequency(scenario, j)
        tm = tracking_metrics(tape, j, from_s=float(tape.time_s[-1]) / 3 if freq else 0.0, frequency_hz=freq)
        m.update(rms_error_deg=math.degrees(tm.rms_error_rad), max_error_deg=math.degrees(tm.max_error_rad))
        if tm.offset_rad is not None and tm.amplitude_ratio is not None and tm.phase_lag_rad is not None:
            m.update(  # a sinusoid's (tracking_metrics gives them with a frequency)
                offset_deg=math.degrees(tm.offset_rad),
                amplitude_ratio=tm.amplitude_ratio,
                phase_lag_deg=math.degrees(tm.phase_lag_rad),
            )
        m.update(
            peak_speed_deg_s=math.degrees(float(np.nanmax(np.abs(tape.true_velocity[:, j])))),
            saturation_time_ms=saturation_time_s(tape, j) * 1e3,
        )
        out.append((tape.joint_names[j], m))
    return out


def held_rows(tape: Tape) -> list[tuple[str, dict]]:
    """Per joint whose reference holds still: how far the run pushed it off its reference
    (the moving joints' reaction torques, a disturbance, a controller's own doing)."""
    moving = set(moving_joints(tape))
    out = []
    for j in range(len(tape.joint_names)):
        if j in moving:
            continue
        error = tape.reference_position[:, j] - tape.true_position[:, j]
        out.append(
            (
                tape.joint_names[j],
                {
                    "max_error_deg": math.degrees(float(np.nanmax(np.abs(error)))),
                    "rms_error_deg": math.degrees(float(np.sqrt(np.nanmean(error**2)))),
                    "peak_speed_deg_s": math.degrees(float(np.nanmax(np.abs(tape.true_velocity[:, j])))),
                },
            )
        )
    return out


def _sinusoid_frequency(scenario, j: int) -> float | None:
    if scenario is None:
        return None
    for seg in scenario.reference:
        if seg.type == "sinusoid" and seg.joint == f"joint_{j + 1}":
            return seg.frequency_hz
    return None


def write_report(
    tape: Tape,
    out_dir: Path,
    title: str,
    scenario=None,
    figures_tape: Tape | None = None,
    note: str = "",
    header: list[str] | None = None,
) -> Path:
    """report.md, metrics.json and .csv, and the figures: metrics over ``tape``, figures of
    ``figures_tape`` (by default the same; a long run's decimated copy), ``note`` said under
    the title, then ``header`` (the run: ``run_header.header_lines``)."""
    from ddarm_sim.analysis.animation import keyframe_strip
    from ddarm_sim.analysis.figures import run_figures

    out_dir.mkdir(parents=True, exist_ok=True)
    shown = tape if figures_tape is None else figures_tape
    figures = run_figures(shown, out_dir / "figures", title)
    figures.append(keyframe_strip(shown, out_dir / "figures" / "arm.png", f"{title}: the arm (reference: grey)"))
    rows = report_rows(tape, scenario)
    lines = [f"# {title}", "", f"{tape.num_rows} ticks, {tape.time_s[-1]:.3f} s simulated.", ""]
    if note:
        lines[2:3] = [note]
    lines += header or []
    if any("settled" in m for _, m in rows):
        lines += [STEP_METRICS_NOTE, ""]
    for name, m in rows:
        lines.append(f"## {name}")
        lines.append("")
        if m.get("settled") is False:
            lines += [
                f"**Not settled**: the run ends with the response at {m['final_deg']:.4g} deg, still "
                f"moving towards the target {m['target_deg']:.4g} deg: no rise or settling time.",
                "",
            ]
        lines.append("| metric | value |")
        lines.append("|---|---|")
        lines += [f"| {k} | {format_cell(v)} |" for k, v in m.items()]
        lines.append("")
    lines.append("## Figures")
    lines += [f"![{f.stem}](figures/{f.name})" for f in figures]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines) + "\n")
    write_metrics(dict(rows), out_dir)
    return path


#: what the report says of its step metrics (analysis/metrics.py holds the definitions)
STEP_METRICS_NOTE = (
    "Step metrics: `target_deg` is the commanded final value, `final_deg` the response's last sample. "
    "A settled response's times are the paper's (5.2), against its final value; a response that has "
    "not settled has no rise or settling time. `overshoot_pct` is past the final value, "
    "`overshoot_past_target_pct` past the target, each a percentage of the step."
)


def format_cell(value: float | bool) -> str:
    """A metric in a report's table: 4 significant digits, yes/no, - for none."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    return "-" if math.isnan(value) else f"{value:.4g}"


def metrics_json(data) -> str:
    """Metrics (nested dicts) as JSON for scripts, NaN as null."""
    import json

    def clean(v):
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        return None if isinstance(v, float) and math.isnan(v) else v

    return json.dumps(clean(data), indent=2) + "\n"


def metrics_csv(data, columns: tuple[str, ...]) -> str:
    """Metrics (nested dicts, as many levels as ``columns`` before ``metric``) as CSV
    rows, one value a row (long form: a spreadsheet's pivot or pandas' ``pivot_table``
    makes the wide table); NaN (none) as an empty cell, flags as True/False."""
    import csv
    import io

    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow([*columns, "metric", "value"])

    def rows(prefix: tuple[str, ...], v) -> None:
        if isinstance(v, dict):
            for k, x in v.items():
                rows((*prefix, k), x)
        else:
            if len(prefix) != len(columns) + 1:
                raise ValueError(f"metrics nested {len(prefix) - 1} deep, columns {columns}")
            writer.writerow([*prefix, "" if isinstance(v, float) and math.isnan(v) else v])

    rows((), data)
    return out.getvalue()


def write_metrics(data: dict, out_dir: Path, columns: tuple[str, ...] = ("joint",)) -> None:
    """The report's metrics beside it, for scripts: metrics.json ({joint: {metric:
    value}}, a level per column) and metrics.csv (``metrics_csv``)."""
    (out_dir / "metrics.json").write_text(metrics_json(data))
    (out_dir / "metrics.csv").write_text(metrics_csv(data, columns))


def analyze_bag(
    bag: Path | str,
    scenario=None,
    start_s: float | None = None,
    end_s: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Path:
    """``ddarm analyze``: the report (and figures) of a recorded run beside its bag, over
    ``start_s``..``end_s`` of it (seconds of log time; default the whole run, at most
    HEAD_ROWS ticks from the start), checked against ``scenario`` when one is given.
    ``progress``: that of reading the bag (``bag_to_tape``). Returns the report's path."""
    if start_s is not None and end_s is not None and not end_s > start_s:
        raise DDArmError(f"--end ({end_s:g} s) must be after --start ({start_s:g} s)")
    if start_s is not None and start_s < 0:
        raise DDArmError(f"--start must be >= 0 s, got {start_s:g}")
    bag_file = BagFile(Path(bag))
    first = next((m for _, _, m in bag_file.decoded({"/ddarm/reference"})), None)  # its first window
    if scenario is not None and first is not None:
        check_bag_is_of(bag, first, scenario)
    start_ns = None if start_s is None else int(round(start_s * 1e9))
    end_ns = None if end_s is None else int(round(end_s * 1e9))
    if start_ns is not None and bag_file.end_ns is not None and start_ns > bag_file.end_ns:
        raise DDArmError(f"{bag}: --start {start_s:g} s is past the bag's end ({bag_file.end_ns * 1e-9:.3f} s)")
    head_ns = None  # at most HEAD_ROWS ticks: their decoded messages fit in memory
    if first is not None and first.period > 0:
        head_ns = (start_ns or 0) + tapes.HEAD_ROWS * int(round(first.period * 1e9))
        if (end_ns is not None and end_ns <= head_ns) or bag_file.end_ns is None or bag_file.end_ns < head_ns:
            head_ns = None
    tape = bag_to_tape(bag_file, head_ns or end_ns, start_ns, progress)
    notes = []
    if start_ns is not None or end_ns is not None or head_ns is not None:
        notes.append(
            f"{bag_file.length_s:.3f} s recorded; metrics and figures over {tape.time_s[0]:.3f}-"
            f"{tape.time_s[-1]:.3f} s ({tape.num_rows} ticks"
            + (
                ": a run is analysed up to HEAD_ROWS ticks at a time, analysis/tape.py)."
                if head_ns is not None
                else ", `--start` / `--end`)."
            )
        )
    if bag_file.truncation is not None:
        planned = f" of the run's {first.end_tick + 1}" if first is not None else ""
        notes.append(
            f"The bag is truncated (its recorder was killed?): {tape.num_rows} ticks{planned} are in it; "
            f"the rest is lost."
        )
    from ddarm_sim.analysis.run_header import RunFacts, accepted_trajectories, header_lines

    facts = RunFacts.read(Path(bag).parent)
    ran = "ddarm launch" if facts is not None else "a recorded run"
    return write_report(
        tape,
        Path(bag).parent,
        f"DDArm run: {scenario.name if scenario else Path(bag).name}",
        scenario,
        note=" ".join(notes),
        header=header_lines(scenario, facts, accepted_trajectories(bag_file), ran),
    )


def check_bag_is_of(bag: Path | str, first, scenario) -> None:
    """Refuse to analyse a bag as a scenario it was not recorded from: the bag's first
    /ddarm/reference (``first``) must be the scenario's reference."""
    from ddarm_description.indirect_drive import select_arm
    from ddarm_description.params import load_arm_params

    reference = scenario.reference_object(select_arm(scenario.arm, load_arm_params()))
    expected = reference.sample(max(first.num_samples, 1), scenario.period_s, first.start_tick).position
    got = np.asarray(first.position, dtype=float).reshape(-1, 6)  # its first window
    if (
        first.end_tick != scenario.num_ticks
        or got.shape != expected.shape
        or not np.allclose(got, expected, rtol=0.0, atol=1e-9)
    ):
        moving = lambda a: [f"joint_{j + 1}" for j in range(6) if np.ptp(a[:, j]) > 1e-9] or ["none"]  # noqa: E731
        raise DDArmError(
            f"{bag} was not recorded from scenario {scenario.name!r}: its reference differs "
            f"({first.end_tick + 1} samples, the first {got.shape[0]} moving {', '.join(moving(got))}; "
            f"the scenario's: {scenario.num_ticks + 1} samples, the first {expected.shape[0]} moving "
            f"{', '.join(moving(expected))})"
        )
