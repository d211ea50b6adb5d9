"""Long runs in bounded memory: the reference in windows and the tape streamed to files
give the bits of the whole-in-memory run (the guard rail of ``ddarm simulate``)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ddarm_control.trajectories import reference as trajectory
from ddarm_sim.analysis.tape import FIELDS, Tape, TapeStream
from ddarm_sim.runs.scenario import find_scenario, load_scenario
from ddarm_sim.runs.simulate import simulate

#: a scenario with a feedforward, a step of joint 4 and a second joint moving
SCENARIO = "two_joints_4_6_full"


def short(name: str, duration_s: float):
    return dataclasses.replace(load_scenario(find_scenario(name)), duration_s=duration_s)


def same(a: Tape, b: Tape) -> bool:
    return all(np.array_equal(getattr(a, f), getattr(b, f), equal_nan=True) for f in FIELDS)


@pytest.fixture(scope="module")
def whole() -> Tape:
    """The run with its reference in one window, its tape in memory."""
    s = short(SCENARIO, 0.8)
    original = trajectory.WINDOW_TICKS
    trajectory.WINDOW_TICKS = s.num_ticks + 1
    try:
        return simulate(s)
    finally:
        trajectory.WINDOW_TICKS = original


@pytest.mark.parametrize("window", [1, 7, 256])
def test_a_reference_in_windows_gives_the_bits_of_the_whole(monkeypatch, whole, window):
    """Windows of 1, 7 and 256 ticks (boundaries inside the step and the motion)."""
    monkeypatch.setattr(trajectory, "WINDOW_TICKS", window)
    assert same(simulate(short(SCENARIO, 0.8)), whole)


def test_the_same_run_differs_when_the_reference_differs(whole):
    """The comparison can fail: another reference gives other bits."""
    assert not same(simulate(short("two_joints_4_6_none", 0.8)), whole)


def test_a_streamed_tape_reads_back_as_the_one_in_memory(tmp_path, whole):
    """Chunks of 97 rows (no boundary on a window's), the first 150 rows and every 40th
    kept in memory."""
    rows = whole.num_rows
    stream = TapeStream(tmp_path / "tape", rows, whole.joint_names, chunk_rows=97, head_rows=150, figure_rows=21)
    result = simulate(short(SCENARIO, 0.8), tape=stream)
    assert result.num_rows == rows and result.stride == 39
    back = result.open()
    assert same(back, whole) and back.joint_names == whole.joint_names
    assert isinstance(back.position, np.memmap)  # read from disk, not loaded
    assert same(result.head, whole.rows(0, 150))
    assert same(result.decimated, whole.rows(0, rows, 39))
    assert same(Tape.load(tmp_path / "tape"), whole)


def test_a_stream_stopped_early_is_a_shorter_readable_tape(tmp_path, whole):
    """``close`` after row 300 of 801 (an interrupted run): the files hold rows 0..300,
    row 300 as far as it was written."""
    stream = TapeStream(tmp_path / "tape", whole.num_rows, whole.joint_names, chunk_rows=64)
    for k in range(301):
        stream.row(k, **{f: getattr(whole, f)[k] for f in FIELDS})
    stream.close()
    back = Tape.open(tmp_path / "tape")
    assert back.num_rows == 301 and same(back, whole.rows(0, 301))


def test_ddarm_simulate_streams_a_long_run_and_reports_from_its_first_rows(tmp_path, monkeypatch, capsys):
    """A run longer than HEAD_ROWS (here 200 rows) is written to out/tape/ as it runs, with
    its report's metrics over the first rows and its figures from the decimated copy;
    a short one is tape.npz, as users' scripts read it. Either equals ``simulate``'s."""
    from ddarm_sim import cli
    from ddarm_sim.analysis import tape as tapes

    expected = simulate(load_scenario(find_scenario("step_joint_6")))
    monkeypatch.setattr(tapes, "HEAD_ROWS", 200)
    assert cli.main(["simulate", "step_joint_6", "--out", str(tmp_path / "long")]) == 0
    assert not (tmp_path / "long" / "tape.npz").exists()
    assert same(Tape.open(tmp_path / "long" / "tape"), expected)
    report = (tmp_path / "long" / "report.md").read_text()
    assert "601 ticks, 0.6 s simulated. Metrics over the first 0.199 s (200 ticks)" in report, report
    assert (tmp_path / "long" / "figures" / "arm.png").stat().st_size > 0
    monkeypatch.setattr(tapes, "HEAD_ROWS", 10**6)
    assert cli.main(["simulate", "step_joint_6", "--out", str(tmp_path / "long")]) == 0  # the same directory
    assert not (tmp_path / "long" / "tape").exists()  # the earlier run's streamed tape is gone
    assert same(Tape.load(tmp_path / "long" / "tape.npz"), expected)
    assert "601 ticks, 0.600 s simulated." in (tmp_path / "long" / "report.md").read_text()
