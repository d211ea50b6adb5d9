"""References in windows through the graph: the trajectory node sends the reference one
window at a time as /clock reaches it, the feedforward node answers each window, the
servos and controller nodes hold the latest; the run gives ``ddarm simulate``'s bits across
every window boundary (windows of 64 ticks here, 8192 by default)."""

from __future__ import annotations

import numpy as np
import pytest

from ddarm_sim.analysis.bag_tape import bag_to_tape
from ddarm_sim.analysis.tape import FIELDS
from ddarm_sim.recording.bag import read_messages
from ddarm_sim.runs.launch import Launcher
from ddarm_sim.testing import SAME_BITS, TAPE_FIELDS, assert_same_bits, scenario_variant

pytestmark = pytest.mark.ros
WINDOW = 64


def windowed(**extra) -> dict:
    return {**SAME_BITS, "trajectory": {"window_ticks": WINDOW}, **extra}


def reference_windows(bag) -> list:
    return [m for _, _, m in read_messages(bag, {"/ddarm/reference"})]


@pytest.mark.parametrize(
    "layout,duration_s,windows_sent",
    [
        ("container", 3.0, 47),  # the whole of Fig. 13's run, 3001 ticks
        ("composed", 1.5, 24),  # 1501 ticks: the slower layout, fewer boundaries
    ],
)
def test_a_reference_in_windows_gives_the_simulate_bits(tmp_path, layout, duration_s, windows_sent):
    """Fig. 13's two joints with full feedforward, in windows of 64 ticks (+16 overlap):
    the last window ends at the last tick."""
    path = scenario_variant(tmp_path, "two_joints_4_6_full", duration_s=duration_s)
    ticks = round(duration_s * 1000)
    result = Launcher(path, tmp_path / "run", layout=layout, quiet=True, node_params=windowed()).run()
    assert result.exit_code == 0
    assert result.coverage is not None and result.coverage.complete, result.coverage
    assert_same_bits(result.bag, path, (*TAPE_FIELDS, "feedforward", "reference_position"))
    windows = reference_windows(result.bag)
    assert [(m.start_tick, m.num_samples) for m in windows[:2]] == [(0, 80), (64, 80)]
    assert len(windows) == windows_sent and {m.reference_id for m in windows} == {1}
    assert {m.end_tick for m in windows} == {ticks} and windows[-1].start_tick + windows[-1].num_samples == ticks + 1
    feedforward = [(m.start_tick, m.num_samples) for _, _, m in read_messages(result.bag, {"/ddarm/feedforward"})]
    assert feedforward == [(m.start_tick, m.num_samples) for m in windows]
    if layout == "container":
        assert_a_part_is_the_whole_s_rows(result.bag)


def assert_a_part_is_the_whole_s_rows(bag) -> None:
    """``bag_to_tape`` of 1.0205-2.0 s (``ddarm analyze --start --end``): ticks 1021..1999,
    each row the whole tape's (the last row's voltage, torque and saturation are tick
    2000's drive state, after the end), reference windows kept only as those ticks need."""
    whole = bag_to_tape(bag)
    part = bag_to_tape(bag, 2_000_000_000, 1_020_500_000)
    assert part.num_rows == 979 and part.time_s[0] == pytest.approx(1.021)
    for name in FIELDS:
        rows = 978 if name in ("voltage", "torque", "saturated") else 979
        np.testing.assert_array_equal(
            getattr(part, name)[:rows], getattr(whole, name)[1021 : 1021 + rows], err_msg=name
        )


def test_a_controller_node_follows_a_reference_in_windows(tmp_path):
    """The controller node (a user's class) holds the latest window as the servos do."""
    path = scenario_variant(
        tmp_path,
        "step_joint_4",
        "ct",
        controllers=[{"class_path": "computed_torque", "joints": ["joint_1", "joint_2", "joint_3", "joint_4"]}],
    )
    result = Launcher(path, tmp_path / "run", layout="container", quiet=True, node_params=windowed()).run()
    assert result.exit_code == 0
    assert len(reference_windows(result.bag)) == 10
    assert_same_bits(result.bag, path)
