"""Every shipped scenario loads; bad files are refused naming the file and the key."""
from __future__ import annotations

from pathlib import Path

import pytest

from ddarm_description.errors import ConfigError
from ddarm_sim.runs.scenario import load_scenario, scenario_dir

SHIPPED = sorted(scenario_dir().glob("*.yaml"))


def test_there_are_shipped_scenarios():
    assert len(SHIPPED) >= 10


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_scenario_loads(path):
    s = load_scenario(path)
    assert s.name == path.stem and s.num_ticks > 0


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    return p


BASE = "name: x\ndescription: y\nduration_s: 1.0\n"


@pytest.mark.parametrize("text,key,reason", [
    (BASE + "duraton_s: 2\n", "scenario.duraton_s", "unknown key"),
    (BASE + "controller: {damping_factr: 1}\n", "scenario.controller.damping_factr", "unknown key"),
    ("name: x\ndescription: y\nduration_s: fast\n", "scenario.duration_s", "expected a number"),
    ("name: x\ndescription: y\n", "scenario.duration_s", "missing key"),
    (BASE + "reference: [{type: jump, joint: joint_1}]\n", "scenario.reference[0].type", "must be one of"),
    (BASE + "plant: {payload_kg: 60}\n", "scenario.plant.payload_kg", "outside [0, 6.0] kg"),
    (BASE + "initial_position_deg: [0, 120, 0, 0, 0, 0]\n", "scenario.initial_position_deg[1]", "outside"),
    ("name: x\ndescription: y\nduration_s: -1\n", "scenario.duration_s", "must be > 0"),
    (BASE + "reference: [{type: sinusoid, joint: joint_4, amplitude_deg: 80, frequency_hz: 5}]\n",
     "scenario.reference", "beyond its 180 deg/s limit"),
    ("name: [unclosed\n", "<file>", "malformed YAML"),
    (BASE + "x: !!python/object/apply:os.system ['echo hacked']\n", "<file>", "malformed YAML"),
])
def test_bad_scenario_is_refused_naming_file_and_key(tmp_path, text, key, reason):
    with pytest.raises(ConfigError) as err:
        load_scenario(_write(tmp_path, text))
    assert err.value.key == key and reason in err.value.reason and "bad.yaml" in err.value.source
