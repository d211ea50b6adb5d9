"""The arm's data (config/ddarm_arm.yaml) as frozen, typed dataclasses.

``load_arm_params()`` reads the one data file strictly (strict_yaml) and checks the
drive identities of eq. (9): K* = sum(Ka*Kt/R) and C = sum(Kt^2/R) over a joint's
motors (joints 2 and 4 have two, section 3.3) against Table 3's printed K* and C.
Derived figures (limits in rad, encoder steps, velocity quanta) are properties, so
no number is typed twice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache
from pathlib import Path

import numpy as np

from .errors import InvariantError
from .paths import arm_data_path
from .published import Identification, Results
from .strict_yaml import load_dataclass, read_yaml

#: Relative tolerance of the eq. (9) identity checks. The inputs are printed to 3
#: significant figures; half a unit in each last digit (up to ~0.25 % for R) propagates
#: to up to ~0.5 % in K* and C. A misread cell (e.g. Kt 0.26 for 6.25) is far outside.
IDENTITY_RTOL = 0.005


@dataclass(frozen=True)
class DH:
    """Table 1 row, standard Denavit-Hartenberg: T = Rz(theta) Tz(s) Tx(a) Rx(alpha)."""

    s_m: float
    a_m: float
    alpha_deg: float

    @property
    def alpha_rad(self) -> float:
        return math.radians(self.alpha_deg)


@dataclass(frozen=True)
class LinkInertial:
    """Table 2 row: mass, centre of mass and inertia about it, in link frame i (3.2)."""

    mass_kg: float
    com_m: tuple[float, float, float]
    inertia_kg_m2: tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]

    def __post_init__(self) -> None:
        if self.mass_kg <= 0:
            raise ValueError(f"mass_kg must be positive, got {self.mass_kg}")
        inertia = np.array(self.inertia_kg_m2)
        if not np.allclose(inertia, inertia.T):
            raise ValueError("inertia_kg_m2 must be symmetric")
        if np.linalg.eigvalsh(inertia).min() <= 0:
            raise ValueError("inertia_kg_m2 must be positive definite")


@dataclass(frozen=True)
class Motor:
    """Table 3 row: torque constant, amplifier gain, armature resistance."""

    kt_nm_per_a: float
    ka: float
    r_ohm: float
    inductance_h: float = 0.0  # eq. (5)'s L; negligible (3.3), kept as an option

    @property
    def kstar_nm_per_v(self) -> float:
        """Eq. (9): torque gain Ka*Kt/R from amplifier input to torque."""
        return self.ka * self.kt_nm_per_a / self.r_ohm

    @property
    def c_nms_per_rad(self) -> float:
        """Eq. (9): back-EMF damping Kt^2/R."""
        return self.kt_nm_per_a**2 / self.r_ohm


@dataclass(frozen=True)
class Actuator:
    """A joint's motors (summed, one common input u: 3.3) and its peak torque.

    The arm is direct drive (gear_ratio 1, no transmission). The three transmission
    fields exist for section 4's comparison plant (ddarm_description.indirect_drive):
    behind gears of ratio r the joint sees r K* and r^2 C (eqs. 13-15), r times the
    motors' peak torque, the transmission inertia r^2 J_T (J_T at the rotor, eq. 16)
    and the transmission friction f_T.
    """

    motors: tuple[Motor, ...]
    printed_c_nms_per_rad: float
    printed_kstar_nm_per_v: float
    peak_torque_nm: float  # of the motors (section 2)
    gear_ratio: float = 1.0
    transmission_inertia_kg_m2: float = 0.0
    transmission_friction_nm: float = 0.0

    @property
    def motor_kstar_nm_per_v(self) -> float:
        """Eq. (9) summed over the motors."""
        return sum(m.kstar_nm_per_v for m in self.motors)

    @property
    def motor_c_nms_per_rad(self) -> float:
        return sum(m.c_nms_per_rad for m in self.motors)

    @property
    def kstar_nm_per_v(self) -> float:
        """Torque gain at the joint: r K* (eq. 15; K* for direct drive)."""
        return self.gear_ratio * self.motor_kstar_nm_per_v

    @property
    def c_nms_per_rad(self) -> float:
        """Back-EMF damping at the joint: r^2 Kt^2/R (eq. 15)."""
        return self.gear_ratio**2 * self.motor_c_nms_per_rad

    @property
    def joint_peak_torque_nm(self) -> float:
        return self.gear_ratio * self.peak_torque_nm

    @property
    def reflected_inertia_kg_m2(self) -> float:
        """r^2 J_T: the transmission's inertia seen at the joint (eq. 13)."""
        return self.gear_ratio**2 * self.transmission_inertia_kg_m2

    @property
    def input_limit_v(self) -> float:
        """Amplifier input limit: the stall input that gives the peak torque (assumption)."""
        return self.peak_torque_nm / self.motor_kstar_nm_per_v


#: the most bits an encoder may read per revolution: beyond any made (a count of 1.5e-9 rad)
MAX_ENCODER_BITS = 32


@dataclass(frozen=True)
class Joint:
    name: str
    dh: DH
    range_deg: float
    link: LinkInertial
    actuator: Actuator
    encoder_bits: int
    velocity_full_scale_deg_s: float
    speed_limit_deg_s: float

    @property
    def lower_rad(self) -> float:
        """Lower end of the movable range, centred on the DH zero (assumption)."""
        return -math.radians(self.range_deg) / 2.0

    @property
    def upper_rad(self) -> float:
        return math.radians(self.range_deg) / 2.0

    @property
    def encoder_step_rad(self) -> float:
        """One encoder count: 2 pi / 2^bits (section 2)."""
        return 2.0 * math.pi / 2**self.encoder_bits

    @property
    def velocity_full_scale_rad_s(self) -> float:
        return math.radians(self.velocity_full_scale_deg_s)

    @property
    def speed_limit_rad_s(self) -> float:
        return math.radians(self.speed_limit_deg_s)


@dataclass(frozen=True)
class VelocityMeasurement:
    levels_per_full_scale: int


@dataclass(frozen=True)
class Amplifier:
    input_limit_rule: str

    def __post_init__(self) -> None:
        if self.input_limit_rule != "peak_torque_over_kstar":
            raise ValueError(f"unknown input_limit_rule {self.input_limit_rule!r}")


@dataclass(frozen=True)
class Servo:
    """The servo circuit's ranges and corner points (ASSUMPTIONs: the paper gives none)."""

    position_signal_range_in_input_ranges: float
    brake_knee_fraction_of_speed_limit: float
    brake_full_fraction_of_speed_limit: float
    brake_lookahead_periods: float
    lag_zero_fraction_of_crossover: float

    def __post_init__(self) -> None:
        if not self.position_signal_range_in_input_ranges > 0:
            raise ValueError("position_signal_range_in_input_ranges must be > 0")
        if not 0 < self.brake_knee_fraction_of_speed_limit <= 1:
            raise ValueError("brake_knee_fraction_of_speed_limit must be in (0, 1]")
        if not self.brake_full_fraction_of_speed_limit > self.brake_knee_fraction_of_speed_limit:
            raise ValueError("brake_full_fraction_of_speed_limit must be above the knee")
        if not self.brake_lookahead_periods >= 0:
            raise ValueError("brake_lookahead_periods must be >= 0")
        if not 0 < self.lag_zero_fraction_of_crossover < 1:
            raise ValueError("lag_zero_fraction_of_crossover must be in (0, 1)")


@dataclass(frozen=True)
class Friction:
    coulomb_fraction_of_peak_torque: float
    viscous_fraction_of_c: float


@dataclass(frozen=True)
class EndStops:
    stiffness_nm_per_rad: tuple[float, ...]
    damping_nms_per_rad: tuple[float, ...]


@dataclass(frozen=True)
class Payload:
    max_kg: float
    tip_offset_m: float


@dataclass(frozen=True)
class RepeatabilitySources:
    torque_noise_fraction_of_peak: float
    external_encoder_bits: int
    feedforward_components: str  # the trials' feedforward (ASSUMPTION, data file)


@dataclass(frozen=True)
class StiffnessSetup:
    """7.2's stiffness measurement, where the paper does not say (ASSUMPTIONs, data file)."""

    load_fraction_of_peak_torque: float
    friction: bool


@dataclass(frozen=True)
class IndirectDrive:
    """Section 4's comparison: the same arm and motors behind gears (all ASSUMPTIONs)."""

    gear_ratio: float
    typical_configuration_deg: tuple[float, ...]
    transmission_friction_fraction_of_peak: float


@dataclass(frozen=True)
class ArmParams:
    """Everything in config/ddarm_arm.yaml. Per-joint arrays are ordered joint_1..6."""

    gravity_m_s2: float
    joints: tuple[Joint, ...]
    velocity_measurement: VelocityMeasurement
    amplifier: Amplifier
    servo: Servo
    friction: Friction
    end_stops: EndStops
    payload: Payload
    repeatability: RepeatabilitySources
    stiffness: StiffnessSetup
    indirect_drive: IndirectDrive
    identification: Identification
    results: Results

    def __post_init__(self) -> None:
        if len(self.joints) != 6:
            raise ValueError(f"the arm has 6 joints, the data file lists {len(self.joints)}")
        if len(self.end_stops.stiffness_nm_per_rad) != 6 or len(self.end_stops.damping_nms_per_rad) != 6:
            raise ValueError("end_stops needs 6 stiffness and 6 damping values")
        if not all(1 <= j.encoder_bits <= MAX_ENCODER_BITS for j in self.joints):
            raise ValueError(f"encoder_bits must be in [1, {MAX_ENCODER_BITS}]")
        if self.velocity_measurement.levels_per_full_scale < 1 or min(vars(self.friction).values()) < 0:
            raise ValueError("velocity_measurement.levels_per_full_scale must be >= 1, friction fractions >= 0")

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    def index(self, joint_name: str) -> int:
        """0-based index of a joint by name; KeyError naming the known joints otherwise."""
        try:
            return self.joint_names.index(joint_name)
        except ValueError:
            raise KeyError(f"unknown joint {joint_name!r}; known: {self.joint_names}") from None

    def _vector(self, f) -> np.ndarray:
        out = np.array([f(j) for j in self.joints], dtype=float)
        out.setflags(write=False)
        return out

    @cached_property
    def kstar(self) -> np.ndarray:
        """Per-joint torque gain K* (N m/V), eq. (9), motors summed."""
        return self._vector(lambda j: j.actuator.kstar_nm_per_v)

    @cached_property
    def back_emf_damping(self) -> np.ndarray:
        """Per-joint C (N m s/rad), eq. (9)."""
        return self._vector(lambda j: j.actuator.c_nms_per_rad)

    @cached_property
    def peak_torque(self) -> np.ndarray:
        """Peak torque at the joint (N m): the motors' (section 2), times r if geared."""
        return self._vector(lambda j: j.actuator.joint_peak_torque_nm)

    @cached_property
    def reflected_inertia(self) -> np.ndarray:
        """r^2 J_T per joint (kg m^2): zero for the direct-drive arm."""
        return self._vector(lambda j: j.actuator.reflected_inertia_kg_m2)

    @cached_property
    def input_limit(self) -> np.ndarray:
        return self._vector(lambda j: j.actuator.input_limit_v)

    @cached_property
    def lower(self) -> np.ndarray:
        return self._vector(lambda j: j.lower_rad)

    @cached_property
    def upper(self) -> np.ndarray:
        return self._vector(lambda j: j.upper_rad)

    @cached_property
    def speed_limit(self) -> np.ndarray:
        return self._vector(lambda j: j.speed_limit_rad_s)

    @cached_property
    def encoder_step(self) -> np.ndarray:
        return self._vector(lambda j: j.encoder_step_rad)

    @cached_property
    def velocity_full_scale(self) -> np.ndarray:
        return self._vector(lambda j: j.velocity_full_scale_rad_s)

    @cached_property
    def velocity_quantum(self) -> np.ndarray:
        """One step of the velocity signal: full scale / 128 (5.1)."""
        return self.velocity_full_scale / self.velocity_measurement.levels_per_full_scale

    @cached_property
    def coulomb_friction(self) -> np.ndarray:
        """Bearing and brush friction (of the motors' peak torque) plus any f_T."""
        return self._vector(
            lambda j: (
                j.actuator.peak_torque_nm * self.friction.coulomb_fraction_of_peak_torque
                + j.actuator.transmission_friction_nm
            )
        )

    @cached_property
    def viscous_friction(self) -> np.ndarray:
        """Bearing viscous friction, a fraction of the motors' own C (not the geared r^2 C)."""
        return self._vector(lambda j: j.actuator.motor_c_nms_per_rad * self.friction.viscous_fraction_of_c)


def check_identities(params: ArmParams, source: str) -> None:
    """Eq. (9) against Table 3's printed columns; raises InvariantError naming the joint."""
    for i, joint in enumerate(params.joints):
        act = joint.actuator
        for label, computed, printed in (
            ("printed_kstar_nm_per_v", act.motor_kstar_nm_per_v, act.printed_kstar_nm_per_v),
            ("printed_c_nms_per_rad", act.motor_c_nms_per_rad, act.printed_c_nms_per_rad),
        ):
            if not math.isclose(computed, printed, rel_tol=IDENTITY_RTOL):
                raise InvariantError(
                    source,
                    f"joints[{i}].actuator.{label}",
                    f"{joint.name}: eq. (9) gives {computed:.4g} from Kt, Ka, R but the "
                    f"table prints {printed:.4g} (tolerance {IDENTITY_RTOL:.1%})",
                )


def load_arm_params(path: Path | str | None = None) -> ArmParams:
    """Load and check the arm's data file (default: the installed config/ddarm_arm.yaml,
    read once per process: the same object every call)."""
    if path is None:
        return _installed_arm_params()
    return _load(Path(path))


@lru_cache(maxsize=1)
def _installed_arm_params() -> ArmParams:
    return _load(arm_data_path())


def _load(path: Path) -> ArmParams:
    return arm_params_from(read_yaml(path), str(path))


def arm_params_from(data: dict, source: str) -> ArmParams:
    """The arm's parameters from a data file's parsed YAML (``source`` names it in the
    errors), checked as the file is: a sweep's variation of the data file
    (ddarm_sim/sweeps) is loaded this way."""
    params = load_dataclass(ArmParams, data, source, "arm")
    check_identities(params, source)
    return params
