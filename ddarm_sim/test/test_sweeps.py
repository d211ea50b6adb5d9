"""``ddarm sweep`` on Dask: the table does not depend on the number of workers (bit for
bit against one worker), a worker killed mid-task costs no trial, a trial that raises is
recorded and the rest complete, a restart runs only what is missing, a cluster is reached
by its scheduler's address, and bad specs are refused before anything runs."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from ddarm_description.errors import ConfigError
from ddarm_sim.sweeps.spec import trial_seed
from ddarm_sim.sweeps.sweep import prepare, sweep
from ddarm_sim.testing import free_port

HERE = Path(__file__).parent

BASE = {
    "name": "payload_and_gain",
    "scenario": "step_joint_4",
    "axes": [
        {"key": "plant.payload_kg", "values": [0.0, 2.0]},
        {"key": "controller.damping_factor", "linspace": {"start": 0.9, "stop": 1.0, "num": 2}},
    ],
    "metrics": ["delay_time_ms", "overshoot_pct", "final_deg"],
    "joints": ["joint_4"],
}


def _spec(tmp_path: Path, **changes) -> Path:
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump({**BASE, **changes}))
    return path


def test_two_workers_give_one_workers_table_bit_for_bit(tmp_path):
    spec = _spec(tmp_path, trials=2, trial_seed_key="plant.seed")
    one = sweep(spec, tmp_path / "one", workers=1)
    two = sweep(spec, tmp_path / "two", workers=2)
    assert (one.trials, one.failed) == (8, 0)
    assert one.table.read_bytes() == two.table.read_bytes()
    rows = one.table.read_text().splitlines()
    assert len(rows) == 1 + 8 and rows[0].startswith("plant.payload_kg,controller.damping_factor,point,trial,seed")
    # each trial's seed is (sweep seed, point, trial)'s, whoever ran it
    assert rows[1].split(",")[4] == str(trial_seed(0, 0, 0)) and rows[2].split(",")[4] == str(trial_seed(0, 0, 1))
    # the payload the feedforward does not know moves the step's end (an independent fact
    # of the physics: more inertia and gravity load, the same gains)
    finals = {r.split(",")[0]: float(r.split(",")[-2]) for r in rows[1:]}
    assert finals["2.0"] != finals["0.0"]
    assert (one.out / "report.md").is_file() and list(one.out.glob("final_deg_vs_plant_payload_kg.png"))
    assert (one.out / "final_deg_joint_4_map.png").is_file()  # two numeric axes: a heat map


def test_a_point_that_raises_is_recorded_and_the_rest_complete_and_a_restart_runs_only_what_is_missing(tmp_path):
    sys.path.insert(0, str(HERE))  # (the workers import the probe by name from the same path)
    spec = _spec(tmp_path, metric_function="sweep_probes:fails_with_a_payload")
    r = sweep(spec, tmp_path / "out", workers=2)
    assert (r.trials, r.ran, r.failed) == (4, 4, 2)
    text = r.table.read_text()
    assert text.count("no metric for a payload of 2.0 kg") == 2 and text.count("joint_4") == 2
    log = tmp_path / "out" / "trials.jsonl"
    lines = log.read_text().splitlines()
    log.write_text("\n".join(lines[:-1]) + "\n" + lines[-1][:10])  # one trial lost, one cut short
    again = sweep(spec, tmp_path / "out", workers=1)
    assert (again.trials, again.ran, again.failed) == (4, 1, 2)
    assert again.table.read_text() == text


def test_a_worker_killed_mid_task_costs_no_trial(tmp_path, monkeypatch):
    sys.path.insert(0, str(HERE))
    monkeypatch.setenv("DDARM_SWEEP_KILL_MARKER", str(tmp_path / "killed"))
    r = sweep(_spec(tmp_path, metric_function="sweep_probes:kills_its_worker_once"), tmp_path / "out", workers=2)
    assert (tmp_path / "killed").is_file()  # a worker was killed (SIGKILL) in a task
    assert (r.trials, r.ran, r.failed) == (4, 4, 0)
    assert r.table.read_text().count("joint_4") == 4


def test_a_sweep_runs_on_a_cluster_given_by_its_schedulers_address(tmp_path):
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")])}
    procs = [
        subprocess.Popen(
            [*dask, "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        time.sleep(1.0)
        procs.append(
            subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1", "--no-dashboard"],
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
        r = sweep(_spec(tmp_path), tmp_path / "out", scheduler=address)
        local = sweep(_spec(tmp_path), tmp_path / "local", workers=1)
        assert (r.trials, r.failed) == (4, 0)
        assert r.table.read_bytes() == local.table.read_bytes()
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            p.wait(30)


@pytest.mark.parametrize(
    "changes, key, reason",
    [
        ({"stray": 1}, "sweep.stray", "unknown key"),
        ({"axes": [{"key": "plant.payload_kg", "values": []}]}, "sweep", "no values"),
        (
            {"axes": [{"key": "plant.payload_kg", "normal": {"mean": 0.0, "sd": 0.1, "num": 3}}]},
            "normal",
            "seed: missing key",
        ),
        ({"axes": [{"key": "plant.payload", "values": [1.0]}]}, "point 0", "unknown key"),
        ({"axes": [{"key": "plant.payload_kg", "values": ["heavy"]}]}, "point 0", "expected a number"),
        ({"trials": 3}, "sweep", "trial_seed_key"),
        ({"combine": "zip", "axes": [BASE["axes"][0], {"key": "duration_s", "values": [0.5]}]}, "sweep", "as many"),
        ({"axes": [{"key": "data.friction.nope", "values": [1.0]}]}, "point 0", "unknown key"),
        ({"axes": [{"key": "plant_data.friction.viscous_fraction_of_c", "values": ["x"]}]}, "point 0", "number"),
        ({"axes": [{"key": "plant.payload_kg", "scale": True, "values": [1.0]}]}, "sweep", "data file keys"),
        ({"runner": "graph", "axes": [{"key": "data.gravity_m_s2", "values": [9.8]}]}, "sweep", "runner graph"),
        ({"runner": "graph", "axes": [{"quantity": "encoder_bits", "values": [14]}]}, "sweep", "runner graph"),
        ({"axes": [{"quantity": "inertia", "values": [1.0]}]}, "sweep", "unknown quantity 'inertia'"),
        ({"axes": [{"quantity": "inertia_scale", "values": [1.0]}]}, "sweep", "needs a joint"),
        ({"axes": [{"quantity": "payload_kg", "joint": "joint_4", "values": [1.0]}]}, "sweep", "takes no joint"),
        ({"axes": [{"quantity": "encoder_bits", "joint": "joint_9", "values": [14]}]}, "sweep", "unknown joint"),
        ({"axes": [{"quantity": "lag_gain", "values": ["ten"]}]}, "sweep", "values are numbers"),
        ({"axes": [{"key": "plant.payload_kg", "quantity": "payload_kg", "values": [1.0]}]}, "sweep", "one of key"),
        ({"axes": [{"values": [1.0]}]}, "sweep", "one of key and quantity"),
        ({"axes": [{"key": "plant.payload_kg", "joint": "joint_4", "values": [1.0]}]}, "sweep", "for a quantity"),
        (
            {"axes": [{"key": "plant.payload_kg", "values": [1.0]}, {"quantity": "payload_kg", "values": [2.0]}]},
            "sweep",
            "plant.payload_kg set by two axes",
        ),
        ({"axes": [{"quantity": "velocity_levels", "values": [0]}]}, "point 0", "levels_per_full_scale"),
        ({"axes": [{"quantity": "encoder_bits", "values": [40]}]}, "point 0", "encoder_bits must be in [1, 32]"),
        ({"axes": [{"quantity": "encoder_bits", "values": [12.5]}]}, "sweep", "a whole number"),
        ({"axes": [{"quantity": "coulomb_friction_scale", "values": [-1.0]}]}, "point 0", "friction fractions >= 0"),
    ],
)
def test_a_bad_spec_is_refused_naming_its_key_before_anything_runs(tmp_path, changes, key, reason):
    with pytest.raises(ConfigError) as caught:
        prepare(_spec(tmp_path, **changes))
    assert key in caught.value.key and reason in caught.value.reason, str(caught.value)


def test_a_scheduler_that_does_not_answer_is_refused(tmp_path):
    with pytest.raises(ConfigError, match="no Dask scheduler answers"):
        sweep(_spec(tmp_path), tmp_path / "out", scheduler=f"tcp://127.0.0.1:{free_port()}")


def test_data_file_axes_change_the_arm_or_only_the_plant_and_a_factor_of_one_changes_nothing(tmp_path):
    """``data.KEY`` changes the arm (plant and controllers), ``plant_data.KEY`` the plant
    only, ``scale`` multiplies the file's value: link 6 1.1 x heavier in the plant only,
    in the whole arm (the servo's gains then follow it), and 1.0 x: three different step
    responses, and the factor of one gives the unvaried run's metrics exactly."""
    import csv

    from ddarm_sim.analysis.report import report_rows
    from ddarm_sim.runs.scenario import find_scenario, load_scenario
    from ddarm_sim.runs.simulate import simulate

    def run(key: str, factor: float) -> dict:
        spec = _spec(
            tmp_path,
            scenario="fig9_joint_6_critical",
            axes=[{"key": key, "scale": True, "values": [factor]}],
            metrics=["delay_time_ms", "final_deg"],
            joints=["joint_6"],
        )
        out = tmp_path / f"{key}-{factor}"
        sweep(spec, out, workers=1)
        with open(out / "results.csv") as f:
            (row,) = csv.DictReader(f)
        return {m: float(row[m]) for m in ("delay_time_ms", "final_deg")}

    plant_only = run("plant_data.joints[5].link.mass_kg", 1.1)
    whole_arm = run("data.joints[5].link.mass_kg", 1.1)
    one = run("plant_data.joints[5].link.mass_kg", 1.0)
    scenario = load_scenario(find_scenario("fig9_joint_6_critical"))
    plain = dict(report_rows(simulate(scenario), scenario))["joint_6"]
    assert one == {m: plain[m] for m in one}  # floats by repr in the table: exact
    assert len({tuple(r.values()) for r in (plant_only, whole_arm, one)}) == 3, (plant_only, whole_arm, one)
    assert plant_only["delay_time_ms"] > one["delay_time_ms"]  # a heavier link, the same gains: slower


@pytest.mark.ros
def test_a_sweep_through_the_graph_gives_simulates_table_byte_for_byte(tmp_path):
    """``runner: graph``: each trial launched through the node graph (the container) and
    its bag analysed gives the table of the same sweep run by ``ddarm simulate``, byte for
    byte (every layout has simulate's bits)."""
    axes = [{"key": "plant.payload_kg", "values": [0.0, 2.0]}, {"key": "duration_s", "values": [0.4]}]
    tables = []
    for runner in ("simulate", "graph"):
        out = tmp_path / runner
        result = sweep(_spec(tmp_path, axes=axes, runner=runner), out, workers=2)
        assert result.failed == 0, (out / "trials.jsonl").read_text()[-2000:]
        tables.append((out / "results.csv").read_text())
    assert tables[0] == tables[1] and tables[0].count("\n") == 3


def _loaded(tmp_path: Path, axis: dict, **changes):
    """The (scenario, controllers' arm, plant's arm) of a one-point sweep over ``axis``."""
    from ddarm_sim.sweeps.spec import load_trial, scenario_path

    path = _spec(tmp_path, axes=[axis], **changes)
    spec, _, (trial,) = prepare(path)
    return load_trial(spec, scenario_path(spec, path), trial)


def test_each_named_quantity_lands_on_what_its_documentation_says(tmp_path):
    """sweeps/quantities.py against the loaded objects: each quantity's value arrives in
    the scenario field or the data-file figure the README's table names, the others
    untouched (the data file as loaded, independent of the quantity's key spelling)."""
    import numpy as np

    from ddarm_description.params import load_arm_params

    arm = load_arm_params()
    scenario, params, plant = _loaded(tmp_path, {"quantity": "inertia_scale", "joint": "joint_4", "values": [1.1]})
    assert params is not None and plant is not None
    mass = [j.link.mass_kg for j in arm.joints]
    assert [j.link.mass_kg for j in params.joints] == mass  # the controllers keep the identified links
    assert np.allclose([j.link.mass_kg for j in plant.joints], mass[:3] + [1.1 * m for m in mass[3:]])
    for k in range(6):
        expected = np.asarray(arm.joints[k].link.inertia_kg_m2) * (1.1 if k >= 3 else 1.0)
        assert np.allclose(plant.joints[k].link.inertia_kg_m2, expected)
    assert _loaded(tmp_path, {"quantity": "payload_kg", "values": [2.5]})[0].plant.payload_kg == 2.5
    assert _loaded(tmp_path, {"quantity": "feedforward_payload_kg", "values": [2.5]})[0].feedforward.payload_kg == 2.5
    one = _loaded(tmp_path, {"quantity": "damping_factor", "joint": "joint_4", "values": [0.7]})[0].controller
    assert (one.damping_for("joint_4"), one.damping_for("joint_1")) == (
        0.7,
        one.damping_factor,
    ) and one.damping_factor != 0.7
    assert (
        _loaded(tmp_path, {"quantity": "damping_factor", "values": [0.8]})[0].controller.damping_for("joint_1") == 0.8
    )
    for axis, bits in (({"joint": "joint_6", "values": [12]}, [16, 16, 16, 16, 15, 12]), ({"values": [12]}, [12] * 6)):
        params = _loaded(tmp_path, {"quantity": "encoder_bits", **axis})[1]
        assert [j.encoder_bits for j in params.joints] == bits
    friction = _loaded(tmp_path, {"quantity": "coulomb_friction_scale", "values": [2.0]})[1].friction
    assert friction.coulomb_fraction_of_peak_torque == 2 * arm.friction.coulomb_fraction_of_peak_torque
    assert (
        _loaded(tmp_path, {"quantity": "viscous_friction_scale", "values": [0.0]})[1].friction.viscous_fraction_of_c
        == 0
    )
    levels = _loaded(tmp_path, {"quantity": "velocity_levels", "values": [64]})[1].velocity_measurement
    assert levels.levels_per_full_scale == 64
    noisy = {"quantity": "torque_noise_fraction", "values": [0.01]}
    noise = _loaded(tmp_path, noisy, trial_seed_key="plant.seed")[0].plant.torque_noise_sd_nm
    assert np.allclose(noise, [0.01 * t for t in arm.peak_torque])
    assert (
        _loaded(tmp_path, {"quantity": "lag_gain", "values": [5.0]})[1].results.lag_compensator_low_frequency_gain == 5
    )
    assert (
        _loaded(tmp_path, {"quantity": "lag_zero_fraction", "values": [0.2]})[1].servo.lag_zero_fraction_of_crossover
        == 0.2
    )


def test_the_sweeps_readme_lists_every_named_quantity():
    from ddarm_sim.sweeps.quantities import QUANTITIES

    text = (HERE.parent / "ddarm_sim" / "sweeps" / "README.md").read_text()
    listed = {line.split("`")[1] for line in text.splitlines() if line.startswith("| `")}
    assert listed == set(QUANTITIES), listed ^ set(QUANTITIES)
