"""Property-based tests of the ROS-free cores (hypothesis; `make fuzz` runs them at
length): whatever they are given, a scenario file, a user's waypoints, a damaged bag or a
tape either gives a valid result or is refused by name (DDArm's own errors), never another
exception, and what it gives keeps its promise."""

from __future__ import annotations

import copy
import math
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import example, given
from hypothesis import strategies as st

from ddarm_control.feedforward import Feedforward
from ddarm_control.trajectories.reference import Reference
from ddarm_control.trajectories.validation import check_reference, validate_points
from ddarm_control.trajectories.waypoints import follow_on, interpolate_waypoints
from ddarm_description.errors import DDArmError
from ddarm_description.params import load_arm_params
from ddarm_sim.analysis.metrics import step_metrics, tracking_metrics
from ddarm_sim.plant.config import PlantConfig
from ddarm_sim.recording.bag import BagFile, read_messages
from ddarm_sim.recording.schemas import qos_dict, qos_profiles_yaml
from ddarm_sim.recording.writer import BagWriter
from ddarm_sim.runs.overrides import apply_overrides
from ddarm_sim.runs.scenario import load_scenario, scenario_dir

pytestmark = pytest.mark.fuzz
PARAMS = load_arm_params()
SHIPPED = {p.stem: yaml.safe_load(p.read_text()) for p in sorted(scenario_dir().glob("*.yaml"))}

# -- scenario files -------------------------------------------------------------------
leaves = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**12), 10**12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.sampled_from(["joint_4", "step", "full", "direct_drive", "paper", "1e9", "-0"]),
)
trees = st.recursive(
    leaves,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12,
)


def key_paths(tree, prefix=()):
    """Every path into a parsed YAML tree (dict keys and list indexes)."""
    yield prefix
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield from key_paths(v, (*prefix, k))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            yield from key_paths(v, (*prefix, i))


def loads_or_refuses(data) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fuzzed.yaml"
        path.write_text(yaml.safe_dump(data))
        try:
            scenario = load_scenario(path, PARAMS)
        except DDArmError as exc:
            assert str(exc).strip() and "\n" not in str(exc).strip(), exc  # one line
            return
    assert scenario.num_ticks > 0 and math.isfinite(scenario.duration_s)


@given(name=st.sampled_from(sorted(SHIPPED)), data=st.data())
def test_a_mutated_shipped_scenario_loads_or_is_refused_in_one_line(name, data):
    tree = copy.deepcopy(SHIPPED[name])
    tree["duration_s"] = min(float(tree.get("duration_s", 1.0)), 2.0)  # the checks take time per tick
    paths = [p for p in key_paths(tree) if p]
    path = data.draw(st.sampled_from(paths))
    node = tree
    for k in path[:-1]:
        node = node[k]
    action = data.draw(st.sampled_from(["replace", "delete", "add"]))
    if action == "replace":
        node[path[-1]] = data.draw(trees)
    elif action == "delete":
        del node[path[-1]]
    elif isinstance(node, dict):
        node[data.draw(st.text(max_size=8))] = data.draw(trees)
    loads_or_refuses(tree)


@given(tree=trees)
def test_a_random_yaml_tree_is_refused_in_one_line(tree):
    loads_or_refuses(tree)


@given(overrides=st.lists(st.text(max_size=30), max_size=3))
def test_random_overrides_apply_or_are_refused(overrides):
    try:
        out = apply_overrides(SHIPPED["step_joint_4"], overrides, "f")
    except DDArmError:
        return
    assert isinstance(out, dict)


# -- a user's waypoints ---------------------------------------------------------------
@st.composite
def waypoints(draw):
    n = draw(st.integers(1, 5))
    gaps = draw(st.lists(st.floats(0.02, 1.0), min_size=n, max_size=n))
    times = list(np.cumsum(gaps))
    lo, hi = np.degrees(PARAMS.lower), np.degrees(PARAMS.upper)
    pos = [[math.radians(draw(st.floats(lo[j] - 10, hi[j] + 10))) for j in range(6)] for _ in range(n)]
    with_velocity = draw(st.booleans())
    vel = [[draw(st.floats(-3.0, 3.0)) for _ in range(6)] for _ in range(n)] if with_velocity else None
    if vel is not None and draw(st.booleans()):
        vel[-1] = [0.0] * 6
    return times, pos, vel


FF = Feedforward(PARAMS, "full")
Q0 = np.radians([0.0, 45.0, 0.0, 0.0, 0.0, 0.0])


@given(wp=waypoints())
def test_waypoints_are_refused_with_a_reason_or_give_a_reference_through_them_within_every_limit(wp):
    times, pos, vel = wp
    points = [
        {"positions": p, **({"velocities": v} if vel is not None else {})}
        for p, v in zip(pos, vel or [None] * len(pos))
    ]
    traj, reasons = validate_points(list(PARAMS.joint_names), times, points, PARAMS, FF.torque)
    if traj is None:
        assert reasons and all(isinstance(r, str) and r for r in reasons)
        return
    hold = Reference(tuple(Q0)).sample(1, 0.001, 100)
    ref = follow_on(hold, 100, traj.times_s, traj.positions, traj.velocities)
    t = np.arange(ref.num_samples) * ref.period_s
    assert np.all(np.isfinite(ref.position)) and np.all(np.isfinite(ref.velocity))
    # through its waypoints: the curve at each waypoint's time is its position, and the
    # ticks on either side are no further from it than the fastest speed moves in a tick
    times = np.concatenate([[0.0], traj.times_s])
    points = np.vstack([Q0, traj.positions])
    speeds = None if traj.velocities is None else np.vstack([np.zeros(6), traj.velocities])
    at, _, _ = interpolate_waypoints(times, points, speeds, times)
    np.testing.assert_allclose(at, points, atol=1e-9)
    fastest = np.abs(ref.velocity).max(axis=0) * ref.period_s
    for time_s, p in zip(traj.times_s, traj.positions):
        k = time_s / ref.period_s
        lo, hi = int(math.floor(k)), min(int(math.ceil(k)), ref.num_samples - 1)
        assert np.all(np.abs(ref.position[[lo, hi]] - p) <= 1.1 * fastest + 1e-9)
    if traj.velocities is None:  # from rest: never beyond the waypoints' range (with the start)
        every = np.vstack([Q0, traj.positions])
        assert np.all(ref.position >= every.min(axis=0) - 1e-12) and np.all(ref.position <= every.max(axis=0) + 1e-12)
    reasons = check_reference(t, ref.position, ref.velocity, ref.acceleration, PARAMS, FF.torques)
    assert all(isinstance(r, str) and r for r in reasons)
    if not reasons:  # within every limit, as the check says
        assert np.all(ref.position >= np.array(PARAMS.lower) - 1e-9) and np.all(
            ref.position <= np.array(PARAMS.upper) + 1e-9
        )
        assert np.all(np.abs(ref.velocity) <= np.array(PARAMS.speed_limit) * (1 + 1e-9))


# -- a damaged bag --------------------------------------------------------------------
def clock_cdr(ns: int) -> bytes:
    import struct

    return b"\x00\x01\x00\x00" + struct.pack("<iI", *divmod(ns, 1_000_000_000))


def stamp_of(msg) -> int | None:
    """A /clock message's time; None for one a flipped bit gave another shape."""
    clock = getattr(msg, "clock", None)
    return clock.sec * 10**9 + clock.nanosec if hasattr(clock, "sec") and hasattr(clock, "nanosec") else None


def a_bag(directory: Path) -> tuple[Path, list[int]]:
    with BagWriter(directory / "bag") as bag:
        bag.add_topic("/clock", "rosgraph_msgs/msg/Clock", qos_profiles_yaml([qos_dict("best_effort", "volatile")]), "")
        for k in range(300):
            bag.write("/clock", clock_cdr(k * 1_000_000), k * 1_000_000)
            if k % 50 == 49:
                bag.flush()
    return directory / "bag", [k * 1_000_000 for k in range(300)]


@given(cut=st.floats(0.0, 1.0), flips=st.lists(st.tuples(st.floats(0.0, 1.0), st.integers(0, 7)), max_size=4))
def test_a_truncated_or_bit_flipped_bag_reads_whole_messages_or_is_refused(cut, flips):
    with tempfile.TemporaryDirectory() as tmp:
        bag, stamps = a_bag(Path(tmp))
        path = bag / "bag_0.mcap"
        raw = bytearray(path.read_bytes())
        raw = raw[: int(len(raw) * cut)] if cut < 1.0 else raw
        for where, bit in flips:
            if raw:
                raw[min(int(where * len(raw)), len(raw) - 1)] ^= 1 << bit
        path.write_bytes(bytes(raw))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                got = [(log, stamp_of(m)) for _, log, m in read_messages(BagFile(bag))]
            except DDArmError:
                return
        assert len(caught) <= 2, [str(w.message) for w in caught]
        # whole messages only: each read one is one the writer wrote, or a flipped bit's
        valid = set(stamps)
        intact = [(log, s) for log, s in got if log == s and log in valid]
        if not flips:
            assert len(intact) == len(got) and got == sorted(got)


# -- tapes ----------------------------------------------------------------------------
@st.composite
def tapes(draw):
    from test_metrics import tape

    n = draw(st.integers(2, 300))
    t = np.arange(n) * 1e-3
    y = np.array(draw(st.lists(st.floats(-3, 3), min_size=n, max_size=n)))
    r = np.array(draw(st.lists(st.sampled_from([0.0, 0.1, -0.2]), min_size=n, max_size=n)))
    return tape(t, y, r), float(draw(st.floats(0.0, float(t[-1]))))


@given(tape_start=tapes())
def test_metrics_of_any_tape_are_numbers_or_a_named_refusal(tape_start):
    tape, start = tape_start
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a division by zero would be a numpy warning
        try:
            m = step_metrics(tape, 0, start_s=start)
        except DDArmError:
            m = None
        tm = tracking_metrics(tape, 0, frequency_hz=None)
    assert math.isfinite(tm.rms_error_rad) and math.isfinite(tm.max_error_rad)
    if m is not None:
        for value in (m.delay_time_s, m.rise_time_s, m.settling_time_s):
            assert math.isnan(value) or (math.isfinite(value) and value >= 0)
        assert math.isfinite(m.overshoot_fraction) and m.overshoot_fraction >= 0
        assert math.isfinite(m.overshoot_past_target_fraction) and math.isfinite(m.steady_state_error_rad)


# -- the lockstep barrier ----------------------------------------------------------------
offers = st.lists(
    st.tuples(
        st.integers(-1, 6),  # joint index (-1 and 6: no such joint)
        st.integers(-2, 2),  # tick, relative to the barrier's present tick
        st.one_of(st.floats(-20.0, 20.0), st.sampled_from([math.nan, math.inf, -math.inf])),
        st.booleans(),  # whether the barrier declares the missing joints faulted after it
    ),
    max_size=200,
)


@given(offers=offers)
@example(offers=[(0, 0, 1.0, True), (1, 0, 1.0, False)])  # a faulted joint answers the next tick
def test_the_barrier_applies_exactly_each_joints_first_valid_command_of_each_tick(offers):
    """Random interleavings of commands (duplicates, stale and future ticks, unknown
    joints, non-finite values) and faults: what is applied for each tick is exactly, per
    joint, the first finite command offered for that tick while the barrier waited on it,
    or u = 0 for a joint declared faulted; checked against a plain dictionary of offers."""
    from ddarm_sim.stepping.lockstep import LockstepBarrier, Offer

    barrier = LockstepBarrier()
    first: dict[int, float] = {}  # the model: joint -> first valid command of this tick
    faulted: set[int] = set()
    applied: list[tuple[int, np.ndarray, np.ndarray]] = []
    for joint, relative, volts, fault in offers:
        tick = barrier.tick + relative
        outcome = barrier.offer(joint, tick, volts)
        valid = 0 <= joint < 6 and relative == 0 and math.isfinite(volts) and joint not in first
        assert (outcome is Offer.ACCEPTED) == valid, (joint, relative, volts, outcome)
        if valid:
            first[joint] = volts
            faulted.discard(joint)
        if fault:
            faulted |= {int(j) for j in np.flatnonzero(barrier.declare_fault())}
        assert barrier.ready() == (set(first) | faulted == set(range(6)))  # ready exactly when complete
        if barrier.ready():
            u, f = barrier.pending()
            applied.append((barrier.tick, u, f))
            expected = np.array([0.0 if j in faulted else first[j] for j in range(6)])
            np.testing.assert_array_equal(u, expected)
            np.testing.assert_array_equal(f, [j in faulted for j in range(6)])
            barrier.commit()
            first = {}
    assert [t for t, _, _ in applied] == list(range(len(applied)))  # every tick once, in order


noise = st.one_of(st.none(), st.tuples(*[st.floats(0.0, 1.0)] * 6))


@given(
    cfg=st.builds(
        PlantConfig,
        control_period_s=st.sampled_from([0.001, 0.0005]),
        substeps=st.integers(1, 64),
        scheme=st.sampled_from(["rk4", "semi_implicit_euler"]),
        payload_kg=st.floats(0.0, 6.0),
        gravity=st.booleans(),
        back_emf=st.booleans(),
        friction=st.booleans(),
        end_stops=st.booleans(),
        velocity_quantization=st.booleans(),
        inductance_h=noise,
        locked_joints=st.lists(st.sampled_from([f"joint_{i}" for i in range(1, 7)]), unique=True).map(tuple),
        velocity_noise_sd_rad_s=noise,
        position_noise_sd_rad=noise,
        torque_noise_sd_nm=noise,
        seed=st.just(5),
        core=st.sampled_from([None, "compiled", "python"]),
    )
)
def test_a_plant_config_through_the_plant_node_s_parameters_is_the_same_config(cfg):
    """The launcher writes a PlantConfig as the plant node's parameters and the node
    builds its PlantConfig from them (runs/node_params.py, graph/node_parameters.py): the
    same config, whatever it holds (that the node declares each: node_params'
    check_against_declarations, on every launch)."""
    from ddarm_description.strict_yaml import from_parameters, to_parameters

    values = to_parameters(cfg, skip=("control_period_s",))
    assert from_parameters(PlantConfig, values, "test", control_period_s=cfg.control_period_s) == cfg
