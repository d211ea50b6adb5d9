"""The compiled core against the Python formulation it compiles (its oracle).

From the same state and input, one compiled plant tick equals the Python tick to 1e-12
relative, with the same quantized readings and flags (random states and commands, both
sides of Coulomb friction's stick/slip decision, at and past the end stops, with noise,
locked joints, inductance, a disturbance); the compiled servo tick gives the Python law's
bits, and so does the compiled servo over ticks (its windows, repeats and waits); whole runs agree in every metric the report prints, to its printed digits.
"""

from __future__ import annotations

import math
import zlib

import numpy as np
import pytest

import ddarm_core
from ddarm_control.controller import ControllerSpec, JointControl, servo_config
from ddarm_control.joint_servo import Command, CompiledJointServo, JointServo, Waiting, joint_servo
from ddarm_control.servo import CompiledServoLaw, ServoLaw, ServoState, compiled_spec, servo_law
from ddarm_control.trajectories.reference import Sampled
from ddarm_description.params import load_arm_params
from ddarm_sim.plant.disturbance import Disturbance
from ddarm_sim.plant.friction import coulomb_impulse
from ddarm_sim.plant.plant import Plant, PlantConfig

PARAMS = load_arm_params()
NOISE = dict(
    seed=7, velocity_noise_sd_rad_s=(0.02,) * 6, position_noise_sd_rad=(2e-4,) * 6, torque_noise_sd_nm=(0.5,) * 6
)
CONFIGS = {
    "default": {},
    "noise": NOISE,
    "locked": dict(locked_joints=("joint_1", "joint_2", "joint_3")),
    "inductance": dict(inductance_h=(2e-3,) * 6),
    "euler_substeps": dict(scheme="semi_implicit_euler", substeps=4),
    "no_friction_no_emf": dict(friction=False, back_emf=False),
    "true_velocity": dict(velocity_quantization=False, payload_kg=2.0),
}
FLOAT_FIELDS = ("true_position", "true_velocity", "true_acceleration", "torque", "current", "back_emf", "friction")
EXACT_FIELDS = ("tick", "position", "velocity", "voltage", "saturated", "at_limit", "faulted")


def _states(rng: np.random.Generator, n: int):
    """Random (q0, v0, u): a third at rest (Coulomb's stick side), a third slow, a third
    fast; some past the end stops; inputs up to twice the amplifier's range."""
    lower, upper = np.array(PARAMS.lower), np.array(PARAMS.upper)
    limit = np.array(PARAMS.input_limit)
    for k in range(n):
        q0 = rng.uniform(-1.0, 1.0, 6)
        if k % 5 == 0:  # one joint just past a stop
            j = int(rng.integers(6))
            q0[j] = upper[j] + 0.01 if k % 2 else lower[j] - 0.01
        v0 = (0.0, 1e-3, 1.0)[k % 3] * rng.normal(size=6)
        scale = 0.02 if k % 3 == 0 else 2.0  # at rest, inputs that friction may hold
        u = rng.uniform(-scale, scale, 6) * limit * (rng.random(6) < 0.8)
        yield q0, v0, u


def _agree(a, b, quantized: bool = True) -> None:
    """Readings and flags equal, the rest to 1e-12 of the field's scale (an unquantized
    velocity reading is a float like the others)."""
    exact = EXACT_FIELDS if quantized else tuple(f for f in EXACT_FIELDS if f != "velocity")
    for name in exact:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    for name in FLOAT_FIELDS + ("velocity",) * (not quantized):
        x, y = np.asarray(getattr(a, name)), np.asarray(getattr(b, name))
        scale = max(float(np.max(np.abs(x))), 1e-300)
        assert np.max(np.abs(x - y)) <= 1e-12 * scale, (name, x, y)


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_a_compiled_tick_equals_the_python_tick(name: str) -> None:
    rng = np.random.default_rng(zlib.crc32(name.encode()))  # the same cases in every process
    stuck = slid = past_stop = 0
    for q0, v0, u in _states(rng, 120):
        faulted = rng.random(6) < 0.1
        plants = [Plant(PARAMS, PlantConfig(core=core, **CONFIGS[name]), q0, v0) for core in ("python", "compiled")]
        if name == "default":
            for p in plants:  # a force at the tip and a joint torque from the first tick
                p.set_disturbance(Disturbance("link_6", (0.0, 0.0, 0.1), (5.0, -3.0, 2.0), (0.5,) * 6))
        quantized = CONFIGS[name].get("velocity_quantization", True)
        _agree(plants[0].measure(), plants[1].measure(), quantized)
        a, b = (p.step(u, faulted=faulted) for p in plants)
        _agree(a, b, quantized)
        _agree(plants[0].step(-u), plants[1].step(-u), quantized)  # and a second tick from there
        rest = (v0 == 0) & ~faulted
        stuck += int(np.sum(rest & (a.true_velocity == 0)))
        slid += int(np.sum(rest & (a.true_velocity != 0)))
        past_stop += int(a.at_limit.any())
    if CONFIGS[name].get("friction", True) and "locked_joints" not in CONFIGS[name]:
        assert stuck >= 5 and slid >= 5, (stuck, slid)  # both sides of the stick/slip decision
    assert past_stop > 10


def test_the_compiled_coulomb_impulse_equals_the_python_one() -> None:
    rng = np.random.default_rng(3)
    sides = set()
    for _ in range(2000):
        a = rng.normal(size=(6, 6))
        minv = a @ a.T + 0.1 * np.eye(6)
        fc, h = rng.uniform(0.0, 5.0, 6) * (rng.random(6) < 0.9), 1e-3
        v_free = rng.normal(size=6) * 10.0 ** rng.uniform(-5, 0)
        ip, sp = coulomb_impulse(v_free, minv, fc, h)
        ic, sc = ddarm_core.coulomb_impulse(v_free, minv, fc, h)
        np.testing.assert_array_equal(sp, sc)
        np.testing.assert_allclose(ic, ip, rtol=1e-12, atol=1e-12 * max(float(np.max(np.abs(ip))), 1e-300))
        sides.add((bool(sp.any()), bool((~sp).any())))
    assert sides == {(True, True), (False, True), (True, False)}


def _servo_configs():
    for brake in (True, False):
        spec = ControllerSpec(0.9, None, {j: JointControl(brake=brake) for j in PARAMS.joint_names})
        for j in PARAMS.joint_names:
            yield servo_config(PARAMS, spec, j, np.zeros(6))
    lagged = ControllerSpec(
        1.0, None, {j: JointControl(lag_compensator=True) for j in ("joint_1", "joint_4", "joint_6")}
    )
    for j in ("joint_1", "joint_4", "joint_6"):
        config = servo_config(PARAMS, lagged, j, np.zeros(6))
        assert config.lag is not None
        yield config


def test_the_compiled_servo_tick_gives_the_python_laws_bits() -> None:
    rng = np.random.default_rng(11)
    braked = saturated = 0
    for config in _servo_configs():
        law, spec, compiled = ServoLaw(config), compiled_spec(config), CompiledServoLaw(config)
        state, compiled_lag, last, compiled_state = ServoState(), 0.0, None, ServoState()
        knee = config.speed_limit.brake_speed if math.isfinite(config.speed_limit.brake_speed) else 3.0
        for _ in range(300):
            ref, pos = rng.normal(0.0, 0.3, 2)
            vel = rng.normal(0.0, 1.2 * knee)
            tau_ff, vel_ref = rng.normal(0.0, 20.0), rng.normal(0.0, knee)
            add = bool(rng.random() < 0.5)
            u_ff = law.feedforward_voltage(tau_ff, vel_ref, add)
            assert ddarm_core.feedforward_voltage(spec, tau_ff, vel_ref, add) == u_ff
            state, out = law.step(state, ref, pos, vel, u_ff, 1e-3)
            compiled_lag, volts, error, brake, sat = ddarm_core.servo_step(
                spec, compiled_lag, last, ref, pos, vel, u_ff, 1e-3
            )
            last = vel
            assert compiled.feedforward_voltage(tau_ff, vel_ref, add) == u_ff
            compiled_state, compiled_out = compiled.step(compiled_state, ref, pos, vel, u_ff, 1e-3)
            assert (compiled_state, compiled_out) == (state, out)
            assert (volts, error, brake, sat, compiled_lag) == (
                out.voltage,
                out.error,
                out.brake_active,
                out.saturated,
                state.lag_state,
            )
            braked += brake
            saturated += sat
    assert braked > 100 and saturated > 100


def _window(rng: np.random.Generator, start: int) -> tuple[Sampled, int]:
    """A random window of 0-40 samples from ``start`` (now and then none), the reference's
    last tick at its end or beyond it (more windows to come), with a random reference id."""
    n = int(rng.integers(1, 41)) if rng.random() < 0.97 else 0
    column = rng.normal(0.0, 0.3, (n, 1))
    end = start + n - 1 + int(rng.integers(0, 2)) * int(rng.integers(1, 60))
    return Sampled(start, 1e-3, column, rng.normal(0.0, 2.0, (n, 1)), np.zeros((n, 1)), end), int(rng.integers(1, 4))


def _answer_or_error(servo, tick: int, position: float, velocity: float):
    """The servo's answer, or the type of the error it raises (an empty window's)."""
    try:
        return servo.answer(tick, position, velocity)
    except IndexError as exc:
        return type(exc)


def test_the_compiled_servo_over_ticks_answers_as_the_python_one() -> None:
    """Random scripts of windows, feedforward (for this reference or another), a gone
    feedforward node, re-sent, stale and far ticks: every answer and state the same bits."""
    rng = np.random.default_rng(5)
    seen: dict[object, int] = {}
    for config in _servo_configs():
        for require in (True, False):
            python = JointServo(ServoLaw(config), 1e-3, require)
            compiled = joint_servo(CompiledServoLaw(config), 1e-3, require)
            assert isinstance(compiled, CompiledJointServo)
            tick = 0
            for _ in range(400):
                event = rng.random()
                if event < 0.06:
                    ref, rid = _window(rng, tick + int(rng.integers(-5, 10)))
                    python.set_reference(ref, rid)
                    compiled.set_reference(ref, rid)
                elif event < 0.12:
                    torque = rng.normal(0.0, 20.0, int(rng.integers(1, 41)) if rng.random() < 0.97 else 0)
                    rid, add = int(rng.integers(1, 4)), bool(rng.random() < 0.5)
                    bounds = () if rng.random() < 0.3 else (tick + int(rng.integers(-5, 10)),)
                    if bounds and rng.random() < 0.5:
                        bounds += (bounds[0] + len(torque) - 1 + int(rng.integers(0, 30)),)
                    python.set_feedforward(rid, torque, add, *bounds)
                    compiled.set_feedforward(rid, torque, add, *bounds)
                elif event < 0.14:
                    python.feedforward_gone = compiled.feedforward_gone = bool(rng.random() < 0.5)
                else:
                    tick = max(0, tick + int(rng.choice([1, 1, 1, 0, -2, 7])))
                    position, velocity = rng.normal(0.0, 0.3), rng.normal(0.0, 3.0)
                    a, b = (_answer_or_error(s, tick, position, velocity) for s in (python, compiled))
                    assert a == b and type(a) is type(b), (a, b)
                    if isinstance(a, type) and issubclass(a, IndexError):  # an empty window: refused alike
                        seen["empty"] = seen.get("empty", 0) + 1
                        continue
                    assert compiled.state == python.state and compiled.has_feedforward == python.has_feedforward
                    key = ("repeat" if a.repeat else "command") if isinstance(a, Command) else a
                    seen[key] = seen.get(key, 0) + 1
    assert all(seen.get(k, 0) > 20 for k in ("command", "repeat", *Waiting)) and seen.get("empty", 0) > 2, seen


def test_the_composed_servos_answer_together_as_each_alone() -> None:
    """CompiledServos (a composed process's servos answering one state in one call) against
    each joint's CompiledJointServo answering alone, over random scripts of windows, ticks
    and readings (some not finite): the same codes, the same servo states, and each new
    command's bytes those of messages/cdr.py's ``JointCommandCdr.encode`` (which test_cdr.py
    checks against rclpy's serialization)."""
    from ddarm_control.joint_servo import NOT_FINITE, REPEAT, WAITING, CompiledServos
    from ddarm_control.messages.cdr import JointCommandCdr

    rng = np.random.default_rng(11)
    names = PARAMS.joint_names
    seen: dict[object, int] = {}
    configs = list(_servo_configs())
    for trial in range(6):
        joints = sorted(rng.choice(6, size=int(rng.integers(2, 7)), replace=False).tolist())
        picked = [configs[int(rng.integers(len(configs)))] for _ in joints]
        require = bool(trial % 2)
        alone = [joint_servo(CompiledServoLaw(c), 1e-3, require) for c in picked]
        together = [joint_servo(CompiledServoLaw(c), 1e-3, require) for c in picked]
        cdrs = [JointCommandCdr(names[j]) for j in joints]
        servos = CompiledServos(together, joints, [c.layout for c in cdrs])
        tick = 0
        for _ in range(300):
            event = rng.random()
            if event < 0.08:
                k = int(rng.integers(len(joints)))
                ref, rid = _window(rng, tick + int(rng.integers(-5, 10)))
                alone[k].set_reference(ref, rid)
                together[k].set_reference(ref, rid)
            elif event < 0.14:
                k = int(rng.integers(len(joints)))
                torque = rng.normal(0.0, 20.0, int(rng.integers(1, 41)))
                rid, add = int(rng.integers(1, 4)), bool(rng.random() < 0.5)
                alone[k].set_feedforward(rid, torque, add)
                together[k].set_feedforward(rid, torque, add)
            else:
                tick = max(0, tick + int(rng.choice([1, 1, 1, 0, -2, 7])))
                position, velocity = rng.normal(0.0, 0.3, 6), rng.normal(0.0, 3.0, 6)
                if rng.random() < 0.1:
                    (position if rng.random() < 0.5 else velocity)[int(rng.integers(6))] = rng.choice([np.nan, np.inf])
                sec, nanosec = divmod(tick * 1_000_000, 1_000_000_000)
                outs = servos.answer(tick, sec, nanosec, position, velocity)
                assert len(outs) == len(joints)
                for k, (j, out) in enumerate(zip(joints, outs)):
                    if not (np.isfinite(position[j]) and np.isfinite(velocity[j])):
                        assert out == NOT_FINITE, out
                        key = "not finite"
                    else:
                        a = _answer_or_error(alone[k], tick, float(position[j]), float(velocity[j]))
                        if isinstance(a, type):  # an empty window: its error's message
                            assert isinstance(out, str) and "empty" in out, out
                            key = "error"
                        elif isinstance(a, Waiting):
                            assert WAITING[out] is a, (out, a)
                            key = a
                        elif a.repeat:
                            assert out == REPEAT, out
                            key = "repeat"
                        else:
                            c = a
                            expected = cdrs[k].encode(
                                sec, nanosec, c.tick, c.voltage, c.feedforward, c.error, c.brake_active, c.reference_id
                            )
                            assert out == expected, (out, expected)
                            key = "command"
                    assert together[k].state == alone[k].state and together[k].answered == alone[k].answered
                    seen[key] = seen.get(key, 0) + 1
    assert all(seen.get(k, 0) > 10 for k in ("command", "repeat", "not finite", *Waiting)), seen


def test_the_servo_law_runs_in_the_core_the_run_names(monkeypatch: pytest.MonkeyPatch) -> None:
    config = next(_servo_configs())
    monkeypatch.delenv("DDARM_CORE", raising=False)
    assert type(servo_law(config)) is CompiledServoLaw
    assert type(servo_law(config, "python")) is ServoLaw
    monkeypatch.setenv("DDARM_CORE", "python")
    assert type(servo_law(config)) is ServoLaw
    assert type(servo_law(config, "compiled")) is CompiledServoLaw
    with pytest.raises(ValueError, match="core must be one of"):
        servo_law(config, "fortran")  # type: ignore[arg-type]


def test_bad_input_to_the_compiled_core_is_a_python_error() -> None:
    plant = Plant(PARAMS, PlantConfig(core="compiled"))
    for u in ([np.nan] * 6, [0.0] * 5, [[0.0] * 6]):
        with pytest.raises(ValueError, match="u must be 6 finite voltages"):
            plant.step(u)
    with pytest.raises(ValueError, match="faulted"):
        plant.step(np.zeros(6), faulted=[True])
    with pytest.raises(FloatingPointError, match="diverged"):
        Plant(PARAMS, PlantConfig(core="compiled"), v0=np.full(6, 1e200)).step(np.zeros(6))
    core = Plant(PARAMS, PlantConfig(core="compiled"))._core
    with pytest.raises(ValueError, match="noise"):
        core.step(np.zeros(6), 1e-3, None, np.zeros(3), None, None)
    with pytest.raises(ValueError, match="dt"):
        core.step(np.zeros(6), 0.0, None, None, None, None)
    spec = ddarm_core.PlantSpec()  # no numbers: refused, not a crash
    with pytest.raises(ValueError, match="needs 6 values"):
        ddarm_core.PlantCore(
            plant.dynamics.model.saveToString(), spec, np.zeros(6), np.zeros(6), np.zeros(0), None, None
        )
    assert plant.step(np.zeros(6)).tick == 1  # the plant is still usable


def test_the_noise_of_a_block_is_the_noise_of_its_ticks() -> None:
    """``draw_noise`` (simulate's blocks) draws what ``step`` draws tick by tick."""
    a, b = (Plant(PARAMS, PlantConfig(core="compiled", **NOISE)) for _ in range(2))
    torque, position, velocity = a.draw_noise(5)
    sds = (np.array(NOISE["torque_noise_sd_nm"]), np.array(NOISE["position_noise_sd_rad"]))
    for k in range(5):
        np.testing.assert_array_equal(torque[k], b.rng.normal(0.0, 1.0, 6) * sds[0])
        np.testing.assert_array_equal(position[k], b.rng.normal(0.0, 1.0, 6) * sds[1])
        np.testing.assert_array_equal(
            velocity[k], b.rng.normal(0.0, 1.0, 6) * np.array(NOISE["velocity_noise_sd_rad_s"])
        )


@pytest.mark.parametrize(
    "name", ["step_joint_4", "large_step_joint_6_brake", "fig9_joint_1_overdamped", "two_joints_4_6_full", "default"]
)
def test_whole_runs_agree_in_every_metric_the_report_prints(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    from ddarm_sim.analysis.report import format_cell, report_rows
    from ddarm_sim.runs.scenario import find_scenario, load_scenario
    from ddarm_sim.runs.simulate import simulate

    scenario = load_scenario(find_scenario(name))
    printed = {}
    for core in ("python", "compiled"):
        monkeypatch.setenv("DDARM_CORE", core)
        rows = report_rows(simulate(scenario), scenario)
        printed[core] = [(joint, {k: format_cell(v) for k, v in metrics.items()}) for joint, metrics in rows]
    assert printed["python"] == printed["compiled"]
    assert printed["compiled"]
