"""Scenarios: one YAML file per experiment, loaded strictly into typed objects.

Angles in scenario files are in degrees (keys end in _deg), everything else SI.
An unknown key, a missing key or a wrong type is a ConfigError naming the file and
the key; physically impossible values (outside the joint ranges, a payload over
6 kg, a non-positive duration) are refused the same way. Files are parsed with
yaml.safe_load: they cannot construct Python objects.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from ddarm_control.controller import ControllerSpec
from ddarm_control.feedforward import Components, Feedforward
from ddarm_control.trajectories.reference import ReferenceSpec, SegmentSpec  # noqa: F401 (SegmentSpec: a scenario's type)
from ddarm_control.trajectories.validation import ReferenceCheck
from ddarm_core import CORES
from ddarm_description.errors import ConfigError
from ddarm_description.indirect_drive import select_arm
from ddarm_description.params import ArmParams, load_arm_params
from ddarm_description.strict_yaml import load_dataclass, read_yaml
from ddarm_sim.analysis.tape import BYTES_PER_ROW
from ddarm_sim.runs.overrides import apply_overrides


@dataclass(frozen=True)
class PlantSpec:
    payload_kg: float = 0.0
    gravity: bool = True
    friction: bool = True
    locked_joints: tuple[str, ...] = ()
    seed: int | None = None
    velocity_noise_sd_deg_s: tuple[float, ...] | None = None
    torque_noise_sd_nm: tuple[float, ...] | None = None
    #: the core that steps the plant: compiled (ddarm_core) or python (the readable
    #: formulation); not set: the environment's DDARM_CORE, else compiled
    core: str | None = None


@dataclass(frozen=True)
class FeedforwardSpec:
    components: Components = "none"
    payload_kg: float = 0.0  # the feedforward's model of the payload


@dataclass(frozen=True)
class DisturbanceSpec:
    frame: str = ""
    point_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    force_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    joint_torque_nm: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    start_s: float = 0.0


@dataclass(frozen=True)
class ControllerChoice:
    """A controller of the user's (ddarm_control.controllers) for some joints: a class path
    ``package.module:Class`` or a shipped name (``paper``, ``computed_torque``), the
    joints it drives, and its options (numbers, the class's keyword arguments)."""

    class_path: str
    joints: tuple[str, ...]
    options: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True, kw_only=True)
class Scenario(ReferenceSpec):
    """A run: its reference and ticks (ReferenceSpec), the arm, the controllers, the
    feedforward, the plant's options and an optional disturbance."""

    name: str
    description: str
    #: "indirect_drive": section 4's geared comparison arm (ddarm_description.indirect_drive)
    arm: Literal["direct_drive", "indirect_drive"] = "direct_drive"
    controller: ControllerSpec = ControllerSpec()
    #: controllers in place of the paper's servo for some joints (the others keep it)
    controllers: tuple[ControllerChoice, ...] = ()
    feedforward: FeedforwardSpec = FeedforwardSpec()
    plant: PlantSpec = PlantSpec()
    disturbance: DisturbanceSpec | None = None

    @property
    def q_design(self) -> np.ndarray:
        c = self.controller.design_configuration_deg
        return self.q0 if c is None else np.radians(np.array(c, dtype=float))

    def controller_spec(self) -> ControllerSpec:
        return self.controller

    @property
    def servo_joints(self) -> tuple[str, ...]:
        """The joints the paper's servo nodes drive: those no ``controllers`` entry takes."""
        taken = {j for c in self.controllers for j in c.joints}
        return tuple(j for j in load_arm_params().joint_names if j not in taken)


def check_physical(scenario: Scenario, params: ArmParams, source: str) -> None:
    """Refuse physically impossible values, naming the key."""
    if not scenario.duration_s > 0:
        raise ConfigError(source, "scenario.duration_s", f"must be > 0, got {scenario.duration_s}")
    if not 10.0 <= scenario.control_rate_hz <= 20000.0:
        raise ConfigError(source, "scenario.control_rate_hz", "must be within [10, 20000] Hz")
    if not math.isfinite(scenario.duration_s):  # before num_ticks: an infinite run has no tick count
        raise ConfigError(source, "scenario.duration_s", f"must be finite, got {scenario.duration_s}")
    if scenario.num_ticks < 1:
        raise ConfigError(
            source,
            "scenario.duration_s",
            f"{scenario.duration_s:g} s is shorter than one control period ({scenario.period_s:g} s)",
        )
    q0 = scenario.q0
    for i, (q, lo, hi) in enumerate(zip(q0, params.lower, params.upper)):
        if not lo <= q <= hi:
            raise ConfigError(
                source,
                f"scenario.initial_position_deg[{i}]",
                f"{math.degrees(q):g} deg outside the {params.joint_names[i]} range "
                f"[{math.degrees(lo):g}, {math.degrees(hi):g}] deg",
            )
    for key, value in (
        ("plant.payload_kg", scenario.plant.payload_kg),
        ("feedforward.payload_kg", scenario.feedforward.payload_kg),
    ):
        if not 0.0 <= value <= params.payload.max_kg:
            raise ConfigError(
                source, f"scenario.{key}", f"{value} kg outside [0, {params.payload.max_kg}] kg (section 2)"
            )
    for i, seg in enumerate(scenario.reference):
        if seg.joint not in params.joint_names:
            raise ConfigError(
                source,
                f"scenario.reference[{i}].joint",
                f"unknown joint {seg.joint!r} (known: {list(params.joint_names)})",
            )
        if seg.type == "sinusoid" and not seg.frequency_hz > 0:
            raise ConfigError(source, f"scenario.reference[{i}].frequency_hz", "must be > 0")
        for name, value in vars(seg).items():
            if isinstance(value, float) and not abs(value) <= MAX_SEGMENT_VALUE:
                raise ConfigError(
                    source,
                    f"scenario.reference[{i}].{name}",
                    f"{value:g}: must be a finite number of at most {MAX_SEGMENT_VALUE:g} in size",
                )
        if not 0.0 <= seg.start_s < scenario.duration_s:
            raise ConfigError(
                source,
                f"scenario.reference[{i}].start_s",
                f"{seg.start_s:g} s is outside the run's [0, {scenario.duration_s:g}) s: the "
                f"segment would never be seen",
            )
        if seg.type == "ramp" and seg.stop_s is not None and not seg.stop_s > seg.start_s:
            raise ConfigError(
                source,
                f"scenario.reference[{i}].stop_s",
                f"{seg.stop_s:g} s is not after its start_s {seg.start_s:g} s",
            )
    if scenario.disturbance is not None and not 0.0 <= scenario.disturbance.start_s < scenario.duration_s:
        raise ConfigError(
            source,
            "scenario.disturbance.start_s",
            f"{scenario.disturbance.start_s:g} s is outside the run's [0, {scenario.duration_s:g}) s",
        )
    if scenario.plant.core is not None and scenario.plant.core not in CORES:
        raise ConfigError(source, "scenario.plant.core", f"{scenario.plant.core!r} is not one of {list(CORES)}")
    noisy = any(x and max(x) > 0 for x in (scenario.plant.velocity_noise_sd_deg_s, scenario.plant.torque_noise_sd_nm))
    if noisy and scenario.plant.seed is None:
        raise ConfigError(source, "scenario.plant.seed", "noise needs a seed (the runs are reproducible)")
    for key in ("velocity_noise_sd_deg_s", "torque_noise_sd_nm"):
        value = getattr(scenario.plant, key)
        if value is not None and (len(value) != 6 or min(value) < 0):
            raise ConfigError(source, f"scenario.plant.{key}", f"needs 6 values >= 0, got {list(value)}")
    for name in list(scenario.controller.joints) + list(scenario.plant.locked_joints):
        if name not in params.joint_names:
            raise ConfigError(source, "scenario.controller.joints / plant.locked_joints", f"unknown joint {name!r}")
    check_controllers(scenario, params, source)
    if scenario.num_ticks > MAX_TICKS:
        raise ConfigError(
            source,
            "scenario.duration_s",
            f"{_run_size(scenario)}, more than the {MAX_TICKS:.0e} a run may have (its tape alone would take "
            f"{MAX_TICKS * BYTES_PER_ROW / 1e9:.0f} GB): at most {MAX_TICKS / scenario.control_rate_hz:.3g} s "
            f"at this rate",
        )


def _run_size(scenario: Scenario) -> str:
    return f"{scenario.duration_s:g} s at {scenario.control_rate_hz:g} Hz is {scenario.num_ticks:.3g} ticks"


def check_reference_limits(
    scenario: Scenario, params: ArmParams, source: str, progress: Callable[[int, int], None] | None = None
) -> None:
    """The sampled reference within the arm's ranges, speed limits and peak torques, at
    every tick of the run, window by window (its cost grows with the run's length, about
    5 ms per simulated second: the runners check the run fits the machine first).
    ``progress(ticks checked, ticks)`` after each window."""
    rows = scenario.num_ticks + 1
    check = ReferenceCheck(params, Feedforward(params, "full").torques, rows)
    for window in scenario.sampled_windows(params):
        ticks = np.arange(window.start_tick, window.start_tick + window.num_samples)
        check.add(ticks * window.period_s, window.position, window.velocity, window.acceleration)
        if progress is not None:
            progress(min(window.start_tick + window.num_samples, rows), rows)
    reasons = check.reasons()
    if reasons:
        raise ConfigError(source, "scenario.reference", "; ".join(reasons))


#: the largest number a reference segment's key may hold (deg, deg/s, Hz, s): far beyond
#: any range, speed or rate of the arm (the reference's check refuses those by their
#: limits), small enough that sampling a segment cannot overflow
MAX_SEGMENT_VALUE = 1e6
#: the most ticks a scenario may have (11.6 days at 1 kHz): its tape alone, streamed to
#: disk, would take 536 GB, more than the machines DDArm runs on have; checked before the
#: reference is sampled (which takes time in proportion to the ticks)
MAX_TICKS = 10**9
#: the share of the machine's available memory (or free disk) a run may plan to take
MEMORY_SHARE = 0.8


def available_memory_bytes() -> int | None:
    """MemAvailable of /proc/meminfo (Linux), None where it cannot be read."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def free_disk_bytes(directory: Path) -> int | None:
    """Free space for a new file in ``directory`` (or its nearest existing parent)."""
    import shutil

    directory = Path(directory).resolve()
    while not directory.exists() and directory != directory.parent:
        directory = directory.parent
    try:
        return shutil.disk_usage(directory).free
    except OSError:
        return None


def check_room(
    scenario: Scenario,
    source: str,
    bytes_per_tick: float,
    why: str,
    available: int | None = None,
    resource: str = "memory",
) -> None:
    """Refuse, before anything runs, a scenario that would need more than MEMORY_SHARE of
    the ``available`` memory (or disk: ``resource``) at ``bytes_per_tick``, naming what it
    needs and the longest duration that would fit. ``why``: what holds the bytes."""
    available = available_memory_bytes() if available is None and resource == "memory" else available
    if available is None:
        return
    need = (scenario.num_ticks + 1) * bytes_per_tick
    if need > MEMORY_SHARE * available:
        longest = MEMORY_SHARE * available / bytes_per_tick / scenario.control_rate_hz
        raise ConfigError(
            source,
            "scenario.duration_s",
            f"{_run_size(scenario)}; {why}: {bytes_per_tick:g} bytes a tick ({need / 1e9:.3g} GB), and this machine "
            f"has {available / 1e9:.3g} GB of {resource} available: at most about {longest:.3g} s "
            f"({longest / 3600:.3g} h) at this rate",
        )


def check_controllers(scenario: Scenario, params: ArmParams, source: str) -> None:
    """Each ``controllers`` entry names joints of the arm, none twice, and a class that
    imports and builds with its options (the error names the entry)."""
    from ddarm_control.controllers import ControllerError, make_controller

    seen: set[str] = set()
    for i, c in enumerate(scenario.controllers):
        key = f"scenario.controllers[{i}]"
        unknown = [j for j in c.joints if j not in params.joint_names]
        twice = sorted(seen & set(c.joints)) + sorted(j for j in set(c.joints) if c.joints.count(j) > 1)
        if not c.joints or unknown or twice:
            raise ConfigError(
                source, f"{key}.joints", f"needs joints of the arm, each once: unknown {unknown}, taken twice {twice}"
            )
        seen |= set(c.joints)
        try:
            make_controller(c.class_path, params, c.joints, scenario.period_s, scenario.q_design, c.options)
        except ControllerError as exc:
            raise ConfigError(source, f"{key}.class_path", str(exc)) from exc


def load_scenario(
    path: Path | str,
    params: ArmParams | None = None,
    room: Callable[[Scenario, str], None] | None = None,
    progress: Callable[[int, int], None] | None = None,
    overrides: list[str] | None = None,
) -> Scenario:
    """A scenario file, strictly typed and checked (``ConfigError`` names the key).
    ``room(scenario, source)``: a runner's check that the run fits the machine (memory,
    disk), made before the reference's limits, which take time in proportion to the run
    (``progress``: check_reference_limits's). ``overrides``: ``key=value`` changes to the
    file's keys (``apply_overrides``), checked as the file is."""
    params = params or load_arm_params()
    path = Path(path)
    data = read_yaml(path)
    if overrides:
        if not isinstance(data, dict):
            load_dataclass(Scenario, data, str(path), "scenario")  # names what is wrong with it
        data = apply_overrides(data, overrides, str(path))
    scenario = load_dataclass(Scenario, data, str(path), "scenario")
    arm = select_arm(scenario.arm, params)
    check_physical(scenario, arm, str(path))
    if room is not None:
        room(scenario, str(path))
    check_reference_limits(scenario, arm, str(path), progress)
    return scenario


def scenario_dir() -> Path:
    """The shipped scenarios: the source tree, or share/ddarm_sim/scenarios."""
    here = Path(__file__).resolve().parents[2] / "scenarios"
    if here.is_dir():
        return here
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("ddarm_sim")) / "scenarios"


def find_scenario(name_or_path: str) -> Path:
    """A path, or the name of a shipped scenario (with or without .yaml)."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    candidate = scenario_dir() / (name_or_path if name_or_path.endswith(".yaml") else f"{name_or_path}.yaml")
    if candidate.is_file():
        return candidate
    raise ConfigError(name_or_path, "<file>", f"no such scenario file or shipped scenario in {scenario_dir()}")
