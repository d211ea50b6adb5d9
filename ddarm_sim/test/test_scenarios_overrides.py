"""``--set key=value``: a scenario's keys changed for one run, checked as a file is."""

from __future__ import annotations

import pytest

from ddarm_description.errors import ConfigError
from ddarm_sim.runs.overrides import apply_overrides
from ddarm_sim.runs.scenario import find_scenario, load_scenario

BASE = {"name": "x", "duration_s": 1.0, "reference": [{"type": "step", "joint": "joint_4", "amplitude_deg": 10.0}]}


def test_overrides_change_nested_keys_and_list_entries_and_leave_the_original_alone():
    out = apply_overrides(BASE, ["duration_s=2.5", "plant.seed=7", "reference[0].amplitude_deg=-5"], "f")
    assert out["duration_s"] == 2.5 and out["plant"] == {"seed": 7}
    assert out["reference"][0]["amplitude_deg"] == -5 and BASE["reference"][0]["amplitude_deg"] == 10.0
    assert apply_overrides(BASE, ["feedforward.components=full"], "f")["feedforward"] == {"components": "full"}


@pytest.mark.parametrize(
    "override,reason",
    [
        ("junk", "expected key=value"),
        ("=3", "expected key=value"),
        ("reference[2].amplitude_deg=1", "reference has 1 entries: no [2]"),
        ("duration_s.x=1", "its parent is not a mapping"),
        ("plant.seed=[unclosed", "is not YAML"),
    ],
)
def test_a_malformed_override_is_refused_naming_it(override, reason):
    with pytest.raises(ConfigError, match=reason.replace("[", r"\[")):
        apply_overrides(BASE, [override], "f")


def test_an_overridden_scenario_is_checked_as_a_file_is():
    path = find_scenario("step_joint_4")
    assert load_scenario(path, overrides=["duration_s=1.5"]).num_ticks == 1500
    with pytest.raises(ConfigError, match="scenario.nope: unknown key"):
        load_scenario(path, overrides=["nope=1"])
    with pytest.raises(ConfigError, match="scenario.plant.seed"):
        load_scenario(path, overrides=["plant.seed=seven"])
    with pytest.raises(ConfigError, match="outside its range"):
        load_scenario(path, overrides=["reference[0].amplitude_deg=500"])
