"""What the property-based tests (test_fuzz_cores.py) found, one regression test each:
every one of these raised something other than a named refusal, or gave a wrong answer."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import yaml

from ddarm_control.trajectories.validation import validate_points
from ddarm_description.errors import ConfigError, DDArmError
from ddarm_description.params import load_arm_params
from ddarm_sim.analysis.metrics import MetricsError, step_metrics
from ddarm_sim.runs.scenario import find_scenario, load_scenario

PARAMS = load_arm_params()


def scenario_with(tmp_path, **changes):
    data = yaml.safe_load(find_scenario("step_joint_4").read_text())
    data.update(changes)
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize(
    "changes,reason",
    [
        ({"duration_s": 1e-201}, "shorter than one control period"),  # was a run of 0 ticks
        ({"duration_s": float("inf")}, "must be finite"),  # was an OverflowError
        (
            {"reference": [{"type": "point_to_point", "joint": "joint_4", "amplitude_deg": 1.3e156}]},
            "must be a finite number",  # was an OverflowError while sampling
        ),
        ({"\n": 1}, r"scenario.\\n: unknown key"),  # was an error message of two lines
    ],
)
def test_a_scenario_the_fuzzer_broke_is_refused_in_one_line(tmp_path, changes, reason):
    with pytest.raises(ConfigError, match=reason) as caught:
        load_scenario(scenario_with(tmp_path, **changes), PARAMS)
    assert "\n" not in str(caught.value)


def test_a_trajectory_ending_in_motion_is_refused():
    """The last point with a velocity: the reference holds that point after it, so the
    arm would be asked to stop in one tick (it was accepted)."""
    points = [{"positions": [0.0] * 6, "velocities": [0, 0, 0, 0, 0, 1.0]}]
    traj, reasons = validate_points(list(PARAMS.joint_names), [1.0], points, PARAMS)
    assert traj is None and any("last point's velocity must be zero" in r for r in reasons)


def test_step_metrics_of_no_step_are_refused_by_name():
    """A reference that ends where the response starts: the metrics divided by zero."""
    from test_metrics import tape

    t = np.arange(0, 0.1, 1e-3)
    with pytest.raises(MetricsError, match="no step to measure"):
        step_metrics(tape(t, np.zeros_like(t), np.zeros_like(t)), 0, start_s=0.01)
    y = np.where(t > 0.05, 1e-300, 0.0)  # a response that barely moves: no final value, no overflow
    m = step_metrics(tape(t, y, np.where(t >= 0.01, 0.1, 0.0)), 0, start_s=0.01)
    assert not m.settled and math.isnan(m.settling_time_s)


def test_a_bag_cut_to_a_few_bytes_or_with_a_damaged_chunk_is_refused_by_name(tmp_path):
    """mcap's reader raised OSError (a seek before the start) and zstandard's error."""
    from test_fuzz_cores import a_bag

    from ddarm_sim.recording.bag import BagFile, BagTruncatedWarning, read_messages

    for name, damage in (
        ("short", lambda raw: raw[: int(len(raw) * 0.001953125)]),
        ("flipped", lambda raw: flip(raw, int(len(raw) * 0.4375))),
    ):
        bag, _ = a_bag(tmp_path / name)
        path = bag / "bag_0.mcap"
        path.write_bytes(damage(path.read_bytes()))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:  # read up to the damage (with a warning naming the file), or refused by name
                list(read_messages(BagFile(bag)))
            except DDArmError:
                pass
        assert all(issubclass(w.category, BagTruncatedWarning) and str(path) in str(w.message) for w in caught)


def flip(raw: bytes, at: int) -> bytes:
    out = bytearray(raw)
    out[at] ^= 1
    return bytes(out)
