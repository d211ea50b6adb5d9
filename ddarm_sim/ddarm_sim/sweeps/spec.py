"""A sweep's spec (``ddarm sweep SPEC.yaml``): a base scenario, axes over its keys, trials
per point, the metrics to keep; strict like a scenario file (an unknown key, a wrong
type, an empty axis, a distribution without a seed: refused, naming the key).

Its points are the axes' values combined (``product``: every combination, the last axis
fastest; ``zip``: the i-th value of each), each applied to the base scenario as ``ddarm
simulate --set KEY=VALUE`` would (runs/overrides.py), each trial's seed derived from
(the sweep's seed, the point, the trial). Every point's scenario is loaded, and so
checked, before anything runs (``points``).

An axis may also vary the arm's data file (ddarm_description/config/ddarm_arm.yaml), by
the file's own keys: ``data.KEY`` changes the arm for the whole trial (the plant and every
controller: the arm were so), ``plant_data.KEY`` the plant's only (the arm is so, the
controllers know the file's values: an identification's error), e.g.
``data.friction.coulomb_fraction_of_peak_torque`` or ``plant_data.joints[5].link.mass_kg``;
``scale: true`` makes an axis's values factors of the file's value there.
The changed file is checked as the file is when it loads (``load_trial``). A named
``quantity`` (sweeps/quantities.py: ``inertia_scale`` of a joint, ``damping_factor``,
``encoder_bits``, ...) stands for the keys it sets.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ddarm_description.strict_yaml import load_dataclass, read_yaml


@dataclass(frozen=True)
class Linspace:
    """``num`` values evenly from ``start`` to ``stop`` (both included)."""

    start: float
    stop: float
    num: int


@dataclass(frozen=True)
class Normal:
    """``num`` values drawn from a normal distribution (Monte Carlo), seeded."""

    mean: float
    sd: float
    num: int
    seed: int


@dataclass(frozen=True)
class Uniform:
    """``num`` values drawn uniformly from [low, high), seeded."""

    low: float
    high: float
    num: int
    seed: int


@dataclass(frozen=True)
class Axis:
    """What an axis varies, a scenario key (dotted, as ``--set`` takes it) or a named
    ``quantity`` (sweeps/quantities.py: the keys it stands for, of a ``joint`` where it
    takes one), and its values: exactly one of a list, a linspace, a normal or a uniform
    distribution."""

    key: str = ""
    quantity: str = ""
    joint: str = ""  # a quantity's joint (inertia_scale: the joint whose moved links vary)
    values: tuple[Any, ...] | None = None
    linspace: Linspace | None = None
    normal: Normal | None = None
    uniform: Uniform | None = None
    #: the values are factors of the data file's value at ``key`` (a data./plant_data. key:
    #: a number, or a matrix scaled whole), so no figure of the file is typed again
    scale: bool = False

    def __post_init__(self) -> None:
        if bool(self.key) == bool(self.quantity):
            raise ValueError(f"axis {self.name or '?'}: exactly one of key and quantity")
        if self.joint and not self.quantity:
            raise ValueError(f"axis {self.key}: joint is for a quantity")
        if self.quantity and self.scale:
            raise ValueError(f"axis {self.name}: a quantity says itself whether it scales")
        if self.scale and not _scope(self.key):
            raise ValueError(f"axis {self.key}: scale is for data file keys ({DATA}..., {PLANT_DATA}...)")
        given = [n for n in ("values", "linspace", "normal", "uniform") if getattr(self, n) is not None]
        if len(given) != 1:
            raise ValueError(
                f"axis {self.name}: exactly one of values, linspace, normal, uniform (got {given or 'none'})"
            )
        if self.count() < 1:
            raise ValueError(f"axis {self.name}: no values")
        spread = self.normal.sd if self.normal else 0.0
        if spread < 0:
            raise ValueError(f"axis {self.name}: sd must be >= 0, got {spread}")
        if self.quantity:
            for value in self.points():  # an unknown quantity or joint, a value of the wrong type
                self.sets(value)

    @property
    def name(self) -> str:
        """The axis's column in results.csv: its key, or its quantity (``.joint``)."""
        return self.key or (f"{self.quantity}.{self.joint}" if self.joint else self.quantity)

    def sets(self, value: Any) -> list[str]:
        """The ``--set`` lines of this axis at ``value`` (``KEY*=FACTOR`` for a scaled one),
        with their ``data.``/``plant_data.`` prefixes."""
        if self.quantity:
            from ddarm_sim.sweeps.quantities import quantity_sets

            return quantity_sets(self.quantity, self.joint, value)
        return [f"{self.key}{'*' if self.scale else ''}={json.dumps(value)}"]

    def scopes(self) -> set[str]:
        """The prefixes of the keys it sets ("" a scenario key, ``DATA``, ``PLANT_DATA``)."""
        return {_scope(line) for line in self.sets(self.points()[0])}

    def count(self) -> int:
        if self.values is not None:
            return len(self.values)
        return next(d.num for d in (self.linspace, self.normal, self.uniform) if d is not None)

    def points(self) -> list[Any]:
        """The axis's values, as plain Python numbers (a distribution's drawn with its own seed)."""
        if self.values is not None:
            return list(self.values)
        if self.linspace is not None:
            return np.linspace(self.linspace.start, self.linspace.stop, self.linspace.num).tolist()
        if self.normal is not None:
            return (
                np.random.default_rng(self.normal.seed)
                .normal(self.normal.mean, self.normal.sd, self.normal.num)
                .tolist()
            )
        assert self.uniform is not None
        u = self.uniform
        return np.random.default_rng(u.seed).uniform(u.low, u.high, u.num).tolist()


@dataclass(frozen=True)
class SweepSpec:
    name: str
    scenario: str  # a shipped scenario's name or a file (relative to the spec's folder)
    axes: tuple[Axis, ...]
    metrics: tuple[str, ...]  # names of the report's metrics (analysis/report.py report_rows)
    description: str = ""
    combine: Literal["product", "zip"] = "product"
    trials: int = 1
    seed: int = 0
    #: the scenario key each trial's seed goes into (e.g. plant.seed: noise); "" none
    trial_seed_key: str = ""
    joints: tuple[str, ...] = ()  # the joints whose metrics are kept (default: every moving joint)
    #: simulate (in-process, the default) or graph: each trial launched through the node
    #: graph in ``layout`` and its bag analysed (the same bits: every layout gives simulate's)
    runner: Literal["simulate", "graph"] = "simulate"
    layout: Literal["container", "composed", "separate"] = "container"
    metric_function: str = ""  # "module:function" (tape, scenario) -> {joint: {metric: value}}, added

    def __post_init__(self) -> None:
        if not self.axes:
            raise ValueError("axes: at least one axis")
        if self.trials < 1:
            raise ValueError(f"trials must be >= 1, got {self.trials}")
        if self.trials > 1 and not self.trial_seed_key:
            raise ValueError("trials > 1 needs trial_seed_key (the scenario key each trial's seed goes into)")
        names = [a.name for a in self.axes]
        if len(set(names)) != len(names):
            raise ValueError(f"axes: an axis twice in {names}")
        keys = [line.partition("=")[0].rstrip("*") for a in self.axes for line in a.sets(a.points()[0])]
        twice = sorted({k for k in keys if keys.count(k) > 1})
        if twice:
            raise ValueError(f"axes: {', '.join(twice)} set by two axes")
        if self.combine == "zip" and len({a.count() for a in self.axes}) != 1:
            raise ValueError(f"combine zip: every axis needs as many values, got {[a.count() for a in self.axes]}")
        if not self.metrics and not self.metric_function:
            raise ValueError("metrics: at least one (or a metric_function)")
        if self.runner == "graph" and any(a.scopes() - {""} for a in self.axes):
            raise ValueError("runner graph: the nodes read the installed data file, so no data./plant_data. axis")


@dataclass(frozen=True)
class Trial:
    """One run of the sweep: point ``point`` (its axis values ``values``), trial ``trial``
    with its ``seed``; ``key`` names it across restarts."""

    point: int
    trial: int
    values: tuple[Any, ...]
    seed: int
    key: str

    def overrides(self, spec: SweepSpec, prefix: str = "") -> list[str]:
        """The trial's ``--set`` changes of the scenario (``prefix`` "": its axes that are
        scenario keys, and its seed), or of the data file (``DATA``, ``PLANT_DATA``: those
        axes, the prefix taken off)."""
        sets = [
            line.removeprefix(prefix)
            for a, v in zip(spec.axes, self.values, strict=True)
            for line in a.sets(v)
            if _scope(line) == prefix
        ]
        if prefix:
            return sets
        return sets + ([f"{spec.trial_seed_key}={self.seed}"] if spec.trial_seed_key else [])


#: an axis key's prefix that makes it a key of the arm's data file (module docstring)
DATA, PLANT_DATA = "data.", "plant_data."


def _scope(key: str) -> str:
    return next((p for p in (PLANT_DATA, DATA) if key.startswith(p)), "")


def load_trial(spec: SweepSpec, base: Path, trial: Trial):
    """The trial's scenario, the arm its controllers know and the arm its plant is (None:
    the same), each checked as its file is (ConfigError naming the key)."""
    from ddarm_description.params import arm_params_from
    from ddarm_description.paths import arm_data_path
    from ddarm_sim.runs.scenario import load_scenario

    scenario = load_scenario(base, overrides=trial.overrides(spec))
    data_sets, plant_sets = trial.overrides(spec, DATA), trial.overrides(spec, PLANT_DATA)
    if not data_sets and not plant_sets:
        return scenario, None, None
    path = arm_data_path()
    data = _changed(read_yaml(path), data_sets, str(path))
    params = arm_params_from(data, f"{path} ({', '.join(data_sets)})")
    plant = None
    if plant_sets:
        plant = arm_params_from(_changed(data, plant_sets, str(path)), f"{path} (plant: {', '.join(plant_sets)})")
    return scenario, params, plant


def _changed(data: dict, sets: list[str], source: str) -> dict:
    """``data`` with ``sets`` applied (``KEY=VALUE``, or ``KEY*=FACTOR``: the value there scaled)."""
    from ddarm_sim.runs.overrides import apply_overrides, scaled, value_at

    plain = []
    for text in sets:
        key, _, value = text.partition("=")
        if key.endswith("*"):
            key = key[:-1]
            value = json.dumps(scaled(value_at(data, key, source), float(value), source, key))
        plain.append(f"{key}={value}")
    return apply_overrides(data, plain, source)


def load_sweep(path: Path | str) -> SweepSpec:
    return load_dataclass(SweepSpec, read_yaml(path), str(path), "sweep")


def scenario_path(spec: SweepSpec, spec_path: Path) -> Path:
    """The base scenario's file: a file beside the spec, or a shipped scenario."""
    from ddarm_sim.runs.scenario import find_scenario

    beside = spec_path.parent / spec.scenario
    return beside if beside.is_file() else find_scenario(spec.scenario)


def trial_seed(sweep_seed: int, point: int, trial: int) -> int:
    """A trial's seed from (sweep seed, point, trial): the same whoever runs it, whenever."""
    return int(np.random.SeedSequence([sweep_seed, point, trial]).generate_state(1)[0])


def trials(spec: SweepSpec, identity: str) -> list[Trial]:
    """Every trial in order; ``identity`` (the spec's, the base scenario's and the data
    file's text, DDArm's version) goes into each key, so a changed sweep runs again."""
    columns = [a.points() for a in spec.axes]
    combos = list(itertools.product(*columns)) if spec.combine == "product" else list(zip(*columns, strict=True))
    out = []
    for i, values in enumerate(combos):
        for t in range(spec.trials):
            key = hashlib.sha256(json.dumps([identity, i, t, values]).encode()).hexdigest()[:16]
            out.append(Trial(i, t, tuple(values), trial_seed(spec.seed, i, t), key))
    return out
