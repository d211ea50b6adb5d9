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


@pytest.mark.parametrize(
    "text,key,reason",
    [
        (BASE + "duraton_s: 2\n", "scenario.duraton_s", "unknown key"),
        (BASE + "controller: {damping_factr: 1}\n", "scenario.controller.damping_factr", "unknown key"),
        ("name: x\ndescription: y\nduration_s: fast\n", "scenario.duration_s", "expected a number"),
        ("name: x\ndescription: y\n", "scenario.duration_s", "missing key"),
        (BASE + "reference: [{type: jump, joint: joint_1}]\n", "scenario.reference[0].type", "must be one of"),
        (BASE + "plant: {payload_kg: 60}\n", "scenario.plant.payload_kg", "outside [0, 6.0] kg"),
        (BASE + "initial_position_deg: [0, 120, 0, 0, 0, 0]\n", "scenario.initial_position_deg[1]", "outside"),
        ("name: x\ndescription: y\nduration_s: -1\n", "scenario.duration_s", "must be > 0"),
        (
            BASE + "reference: [{type: sinusoid, joint: joint_4, amplitude_deg: 80, frequency_hz: 5}]\n",
            "scenario.reference",
            "beyond its 180 deg/s limit",
        ),
        ("name: [unclosed\n", "<file>", "malformed YAML"),
        (BASE + "x: !!python/object/apply:os.system ['echo hacked']\n", "<file>", "malformed YAML"),
    ],
)
def test_bad_scenario_is_refused_naming_file_and_key(tmp_path, text, key, reason):
    with pytest.raises(ConfigError) as err:
        load_scenario(_write(tmp_path, text))
    assert err.value.key == key and reason in err.value.reason and "bad.yaml" in err.value.source


BASE = "name: x\ndescription: y\ninitial_position_deg: [0, 45, 0, 0, 0, 0]\n"


@pytest.mark.parametrize("written", ["2e-1", "0.2", "2.0e-1", "2E-1", "+2.0e-1"])
def test_a_number_in_exponent_form_is_a_number_however_written(tmp_path, written):
    """PyYAML reads YAML 1.1, where 2e-1 or 1.0e9 are strings; DDArm reads them as numbers."""
    assert load_scenario(_write(tmp_path, BASE + f"duration_s: {written}\n")).duration_s == 0.2


def test_a_run_too_long_for_any_machine_is_refused_before_its_reference_is_sampled(tmp_path):
    """duration_s: 1.0e9 (11.6 days): a clear error that says what fits, not hours of
    sampling, a numpy allocation traceback or the kernel's OOM killer."""
    with pytest.raises(
        ConfigError,
        match=r"scenario.duration_s: 1e\+09 s at 1000 Hz is 1e\+12 ticks, more than "
        r"the 1e\+09 a run may have .* at most 1e\+06 s",
    ):
        load_scenario(_write(tmp_path, BASE + "duration_s: 1.0e9\n"))


@pytest.mark.parametrize("runner", ["simulate", "launch"])
def test_a_run_too_long_for_the_disk_is_refused_before_its_reference_is_checked(tmp_path, monkeypatch, capsys, runner):
    """An hour at 1 kHz on a machine with 1 GB of free disk: `ddarm simulate` (its tape:
    1.9 GB) and `ddarm launch` (its bag: 4.3 GB) refuse it in one line naming the need and
    the longest run that fits, before the reference's limits are sampled (which would take
    a while for a long run) and before any process starts."""
    from ddarm_sim import cli
    from ddarm_sim.runs import launch
    from ddarm_sim.runs import scenario as scenarios

    monkeypatch.setattr(scenarios, "free_disk_bytes", lambda where: 10**9)
    monkeypatch.setattr(launch, "free_disk_bytes", lambda where: 10**9)

    def not_yet(*args):
        raise AssertionError("the reference was checked before the room")

    monkeypatch.setattr(scenarios, "check_reference_limits", not_yet)
    path = _write(tmp_path, BASE + "duration_s: 3600\n")
    args = ["--out", str(tmp_path / "out")] if runner == "simulate" else ["--run-dir", str(tmp_path / "run")]
    assert cli.main([runner, str(path), *args]) == 2
    err = capsys.readouterr().err.strip()
    need = {"simulate": "536 bytes a tick (1.93 GB)", "launch": "1200 bytes a tick (4.32 GB)"}[runner]
    assert err.startswith("ddarm: error: ") and "\n" not in err, err
    assert "scenario.duration_s: 3600 s at 1000 Hz is 3.6e+06 ticks; its " in err and need in err, err
    assert "1 GB of disk available: at most about" in err, err
    assert not (tmp_path / "out").exists() and not (tmp_path / "run").exists()


def test_the_bytes_a_tape_row_takes_are_what_a_simulated_tape_holds():
    """BYTES_PER_ROW (the in-memory and the disk limits) against the arrays of a simulated
    tape (measured with nbytes), so the up-front limits cannot drift."""
    from dataclasses import fields

    from ddarm_sim.analysis.tape import BYTES_PER_ROW
    from ddarm_sim.runs.scenario import check_room, find_scenario
    from ddarm_sim.runs.simulate import simulate

    s = load_scenario(find_scenario("step_joint_6"))
    tape = simulate(s)
    held = sum(getattr(tape, f.name).nbytes for f in fields(tape) if f.name != "joint_names")
    assert held == (s.num_ticks + 1) * BYTES_PER_ROW
    check_room(s, "x", BYTES_PER_ROW, "the tape", available=10**9)  # 0.6 s fits in 1 GB
    with pytest.raises(ConfigError, match=r"the tape: 536 bytes a tick .* of disk available: at most about"):
        check_room(s, "x", BYTES_PER_ROW, "the tape", available=held, resource="disk")  # > 80 % of it


def test_the_reference_check_of_a_long_run_shows_its_progress(tmp_path, capsys):
    """``ddarm simulate`` and ``ddarm launch`` show the check of a run of more than
    CHECK_PROGRESS_TICKS ticks (it takes seconds to minutes) a tenth at a time, up to all
    of its ticks; a shorter run's check says nothing."""
    from ddarm_sim.cli.progress import CHECK_PROGRESS_TICKS, check_progress

    calls = []
    load_scenario(scenario_dir() / "two_joints_4_6_full.yaml", progress=lambda k, n: calls.append((k, n)))
    assert calls and calls[-1] == (3001, 3001) and [k for k, _ in calls] == sorted(k for k, _ in calls)
    show = check_progress("simulate", tty=False)
    for k, n in calls:
        show(k, n)
    assert capsys.readouterr().out == ""
    n = CHECK_PROGRESS_TICKS + 1
    for k in range(0, n, 8192):
        show(k, n)
    show(n, n)
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 11 and lines[0].startswith("[simulate] checking the reference's limits:  0.0%")
    assert lines[-1] == "[simulate] checking the reference's limits: 100.0%"
