"""The controller interface (ddarm_control.controllers): a class of the user's drives
joints in ``ddarm simulate`` and, through the ``controller`` node, in the graph, with the
same bits; the paper's servo is one implementation of it; the computed-torque law
decouples the arm; a class that cannot be imported, raises, returns NaN or the wrong
shape is refused naming it and never applied."""

from __future__ import annotations

import numpy as np
import pytest

from ddarm_control.controllers import Controller, ControllerError, command_of, make_controller, tick_inputs
from ddarm_description.errors import ConfigError
from ddarm_description.params import load_arm_params
from ddarm_sim.recording.bag import read_messages
from ddarm_sim.runs.launch import Launcher
from ddarm_sim.runs.scenario import find_scenario, load_scenario
from ddarm_sim.runs.simulate import simulate
from ddarm_sim.testing import SAME_BITS, TAPE_FIELDS, assert_same_bits, scenario_variant

ARM = load_arm_params()
ALL = list(ARM.joint_names)
Q0 = np.radians([0.0, 45.0, 0.0, -45.0, 0.0, 0.0])


def scenario_with(tmp_path, base: str, controllers: list[dict], name: str = "s") -> str:
    return str(scenario_variant(tmp_path, base, name, controllers=controllers))


def same_tape(a, b) -> None:
    for name in TAPE_FIELDS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_the_paper_servo_through_the_interface_gives_the_servo_nodes_bits(tmp_path):
    """Two paths to the same law: the servo core the nodes run (JointServo) and the
    PaperServo controller class, over Fig. 12's full-feedforward run."""
    path = scenario_with(tmp_path, "feedforward_joint_4_full", [{"class_path": "paper", "joints": ALL}])
    same_tape(simulate(load_scenario(path)), simulate(load_scenario(find_scenario("feedforward_joint_4_full"))))


def test_computed_torque_tracks_the_sinusoid_and_decouples_the_other_joints(tmp_path):
    """Fig. 12's 25 deg, 1 Hz sinusoid on joint 4 at the same closed-loop poles: both the
    model in the loop (section 6) and the paper's decentralised servos with full
    feedforward track it within 0.1 deg RMS once started (the paper servo slightly
    better: 0.063 against 0.070 deg); through the start, where the reference jumps into
    motion, computed torque holds the other joints at least twice as close."""
    ct = simulate(
        load_scenario(
            scenario_with(tmp_path, "feedforward_joint_4_full", [{"class_path": "computed_torque", "joints": ALL}])
        )
    )
    paper = simulate(load_scenario(find_scenario("feedforward_joint_4_full")))

    def errors(t):
        e = np.degrees(t.reference_position - t.true_position)
        started = t.time_s >= 1.0
        return np.sqrt((e[started, 3] ** 2).mean()), np.abs(np.delete(e, 3, axis=1)).max()

    (ct_rms, ct_others), (paper_rms, paper_others) = errors(ct), errors(paper)
    assert ct_rms < 0.1 and paper_rms < 0.1, (ct_rms, paper_rms)
    assert ct_others < paper_others / 2, (ct_others, paper_others)


def test_computed_torque_gains_are_the_paper_servo_poles():
    """Kd = 1/tau, Kp = Kd^2/(4 zeta^2) give e'' + Kd e' + Kp e with the paper servo's
    zeta: check the damping ratio Kd / (2 sqrt(Kp)) and Kd against Table 4's tau."""
    ct = make_controller("computed_torque", ARM, tuple(ALL), 0.001, Q0, {"damping_factor": 0.9})
    assert np.allclose(ct.kd / (2 * np.sqrt(ct.kp)), 0.9)
    table4 = dict(zip(ARM.identification.joints, ARM.identification.feedback_time_constant_s))
    for joint, tau in table4.items():
        assert ct.kd[ARM.index(joint)] == pytest.approx(1.0 / tau)


class Broken(Controller):
    """A controller whose answer is chosen by its ``mode`` option."""

    def __init__(self, arm, joints, period_s, q_design, mode: float = 0.0) -> None:
        super().__init__(arm, joints, period_s, q_design)
        self.mode = mode

    def update(self, inputs):
        if self.mode == 1:
            raise RuntimeError("boom")
        if self.mode == 2:
            return np.full(len(self.joints), np.nan)
        return np.zeros(len(self.joints) + 1)


@pytest.mark.parametrize(
    "mode,expect", [(1, "failed at tick 0: RuntimeError"), (2, "not finite"), (3, "returned shape")]
)
def test_a_bad_answer_is_refused_naming_the_class(mode, expect):
    c = Broken(ARM, ("joint_4",), 0.001, Q0, mode=mode)
    inputs = tick_inputs(0, 0.001, Q0, np.zeros(6), (Q0, np.zeros(6), np.zeros(6)), np.zeros(6))
    with pytest.raises(ControllerError, match=f"controller Broken .*{expect}"):
        command_of(c, inputs)


@pytest.mark.parametrize(
    "entry,expect",
    [
        ({"class_path": "no_such_module:Law", "joints": ["joint_4"]}, "cannot be imported"),
        ({"class_path": "numpy:ndarray", "joints": ["joint_4"]}, "not a subclass"),
        ({"class_path": "paper", "joints": ["joint_9"]}, "needs joints of the arm"),
        ({"class_path": "paper", "joints": ["joint_4"], "options": {"gain": 2.0}}, "could not be built"),
    ],
)
def test_a_scenario_with_a_bad_controller_is_refused_naming_it(tmp_path, entry, expect):
    with pytest.raises(ConfigError, match=expect):
        load_scenario(scenario_with(tmp_path, "step_joint_4", [entry]))


def test_two_controllers_cannot_drive_one_joint(tmp_path):
    with pytest.raises(ConfigError, match="taken twice"):
        load_scenario(
            scenario_with(
                tmp_path,
                "step_joint_4",
                [
                    {"class_path": "paper", "joints": ["joint_4"]},
                    {"class_path": "computed_torque", "joints": ["joint_4", "joint_6"]},
                ],
            )
        )


@pytest.mark.ros
@pytest.mark.parametrize("layout", ["container", "separate"])
def test_computed_torque_in_the_graph_gives_the_simulate_bits(tmp_path, layout):
    """A centralised law for joints 1-4 (one controller node for four joints) beside the
    paper's servos of joints 5 and 6; the launched graph equals ``simulate``."""
    path = scenario_with(tmp_path, "step_joint_4", [{"class_path": "computed_torque", "joints": ALL[:4]}])
    result = Launcher(path, tmp_path / "run", layout=layout, quiet=True, node_params=SAME_BITS).run()
    assert result.exit_code == 0
    assert result.coverage is not None and result.coverage.complete, result.coverage
    assert_same_bits(result.bag, path)
    joints = {m.joint_name for _, _, m in read_messages(result.bag, {"/ddarm/joint_2/command"})}
    assert joints == {"joint_2"}


def test_compare_writes_one_report_with_a_column_per_controller_and_a_figure(tmp_path):
    from ddarm_sim.cli import main

    assert main(["compare", "step_joint_4", "--controllers", "paper,computed_torque", "--out", str(tmp_path)]) == 0
    report = (tmp_path / "report.md").read_text()
    assert "| metric | paper | computed_torque |" in report and "| delay_time_ms |" in report
    assert (tmp_path / "figures" / "compare.png").stat().st_size > 10_000


def test_compare_reports_how_far_each_held_joint_was_pushed(tmp_path, monkeypatch):
    """Every joint is in the report: the moving one's step metrics, and for the five that
    hold, their error. A law that answers 0 V leaves the arm to gravity: joint 2 (the
    shoulder, loaded by the links beyond it) falls off its reference by degrees, while the
    paper's servo holds it within a degree."""
    import json

    from ddarm_sim.cli import main

    (tmp_path / "zero_law.py").write_text(
        "import numpy as np\n"
        "from ddarm_control.controllers import Controller\n"
        "class Zero(Controller):\n"
        "    def update(self, x):\n"
        "        return np.zeros(len(self.indices))\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    out = tmp_path / "out"
    assert main(["compare", "step_joint_4", "--controllers", "paper,zero_law:Zero", "--out", str(out)]) == 0
    report = (out / "report.md").read_text()
    assert "## Held joints" in report
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics["paper"]) == {f"joint_{i}" for i in range(1, 7)}
    assert metrics["paper"]["joint_2"]["max_error_deg"] < 1.0
    assert metrics["zero_law:Zero"]["joint_2"]["max_error_deg"] > 5.0
    assert f"| joint_2 | max_error_deg | {metrics['paper']['joint_2']['max_error_deg']:.4g}" in report
    header, *rows = (out / "metrics.csv").read_text().splitlines()
    assert header == "controller,joint,metric,value"
    assert f"zero_law:Zero,joint_2,max_error_deg,{metrics['zero_law:Zero']['joint_2']['max_error_deg']!r}" in rows


USER_LAW = '''
import numpy as np
from ddarm_control.controllers import Controller

class NanAfter(Controller):
    """Holds its joints (PD), then answers NaN from tick ``bad_tick`` on."""
    def __init__(self, arm, joints, period_s, q_design, bad_tick: float = 100):
        super().__init__(arm, joints, period_s, q_design)
        self.bad_tick = bad_tick

    def update(self, x):
        i = self.indices
        if x.tick >= self.bad_tick:
            return np.full(len(i), np.nan)
        return 60.0 * (x.reference_position[i] - x.position[i]) - 4.0 * x.velocity[i]
'''


@pytest.mark.ros
def test_a_user_class_s_bad_answer_is_never_applied_in_the_graph(tmp_path, monkeypatch):
    """A user's module on PYTHONPATH, named by the scenario: in the graph its NaN answers
    are refused (status naming the class and tick), nothing is published for those ticks,
    the plant faults the joint (u = 0) and the run completes; ``simulate`` stops with the
    same error."""
    (tmp_path / "my_laws.py").write_text(USER_LAW)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("PYTHONPATH", f"{tmp_path}:{__import__('os').environ.get('PYTHONPATH', '')}")
    path = scenario_with(tmp_path, "step_joint_4", [{"class_path": "my_laws:NanAfter", "joints": ["joint_4"]}])
    with pytest.raises(ControllerError, match="controller NanAfter returned .* at tick 100: not finite"):
        simulate(load_scenario(path))
    result = Launcher(path, tmp_path / "run", quiet=True).run()
    assert result.exit_code == 0
    ticks = {int(m.tick) for _, _, m in read_messages(result.bag, {"/ddarm/joint_4/command"})}
    assert set(range(100)) <= ticks and not any(t >= 100 for t in ticks)
    drive = {
        round((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) / 1e6): m
        for _, _, m in read_messages(result.bag, {"/ddarm/drive_state"})
    }
    assert not drive[100].faulted[3] and drive[101].faulted[3] and drive[600].faulted[3]
    assert all(drive[k].voltage[3] == 0.0 for k in range(101, 601))
    log = (tmp_path / "run" / "logs" / "controller_1.log").read_text()
    assert "controller NanAfter returned [nan] at tick 100: not finite" in log, log[-2000:]


@pytest.mark.ros
def test_a_controller_node_whose_class_cannot_be_imported_never_starts(ros_domain):
    node = ros_domain.start(
        "ddarm_control", "controller", params={"class_path": "no_such_package.laws:Law", "joints": ["joint_4"]}
    )
    assert node.wait(60) and node.returncode != 0
    assert "cannot be imported" in node.log()
