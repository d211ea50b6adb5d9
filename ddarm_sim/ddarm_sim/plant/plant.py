"""The plant: the arm as the controllers see it (sections 2-3).

``Plant`` composes the rigid-body dynamics (dynamics.py, eq. 3), the drives
(drive.py, eqs. 4-9), friction (friction.py, eq. 18's f_c), the end stops
(end_stops.py), external disturbances (disturbance.py) and the encoders (encoder.py,
5.1), and integrates them over a control period with the command held
(integrator.py). State is explicit (``state``); randomness comes from a seeded
Generator. The same object runs in-process (``ddarm simulate``) and inside the
plant node, so both give the same bits.

Two cores run ``step``: the compiled one (ddarm_core, C++ against Pinocchio: the
default) and the Python one below, the readable formulation of each equation and the
compiled core's oracle in the tests (a tick of each agrees to rounding, ddarm_core/test).
``PlantConfig.core`` chooses (unset: ``ddarm_core.default_core``). Both draw their noise
from the same seeded Generator in the same order: a seeded run is reproducible with either.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

import ddarm_core
from ddarm_description.model import Arm
from ddarm_description.params import ArmParams
from ddarm_sim.plant.compiled import compiled_core
from ddarm_sim.plant.config import Measurement, PlantConfig, PlantState
from ddarm_sim.plant.disturbance import NO_DISTURBANCE, Disturbance
from ddarm_sim.plant.drive import DriveModel
from ddarm_sim.plant.dynamics import ArmDynamics
from ddarm_sim.plant.encoder import Encoders
from ddarm_sim.plant.end_stops import end_stop_torque
from ddarm_sim.plant.friction import coulomb_impulse, viscous_torque
from ddarm_sim.plant.integrator import SCHEMES


class _Last(NamedTuple):
    """The drive quantities of the last period (what ``measure`` reports with the state)."""

    acc: np.ndarray
    torque: np.ndarray
    voltage: np.ndarray
    current: np.ndarray
    back_emf: np.ndarray
    friction: np.ndarray
    saturated: np.ndarray
    faulted: np.ndarray


def _freeze(*arrays: np.ndarray) -> None:
    """Mark fresh arrays read-only: the plant never changes one once it is handed out."""
    for x in arrays:
        x.flags.writeable = False


class Plant:
    """The simulated arm. ``step(u, dt)`` advances one control period."""

    def __init__(
        self,
        params: Arm | ArmParams,
        config: PlantConfig | None = None,
        q0: np.ndarray | None = None,
        v0: np.ndarray | None = None,
    ) -> None:
        """``config`` None: the paper's arm (``PlantConfig()``, its core the run's default)."""
        config = self.config = config if config is not None else PlantConfig()
        self.dynamics = ArmDynamics(params, payload_kg=config.payload_kg, gravity=config.gravity)
        params = self.params = self.dynamics.params
        self.drive = DriveModel(
            params,
            back_emf=config.back_emf,
            inductance_h=None if config.inductance_h is None else np.array(config.inductance_h),
        )
        rng = np.random.default_rng(config.seed) if config.seed is not None else None
        self.rng = rng
        self.encoders = Encoders(
            params.encoder_step,
            params.velocity_quantum,
            params.velocity_full_scale,
            velocity_noise_sd=_opt(config.velocity_noise_sd_rad_s),
            quantize_velocity=config.velocity_quantization,
            position_noise_sd=_opt(config.position_noise_sd_rad),
            rng=rng,
        )
        self._torque_noise = _opt(config.torque_noise_sd_nm)
        if self._torque_noise is not None and rng is None:
            raise ValueError("torque noise needs a seed")
        self._fc = np.array(params.coulomb_friction) if config.friction else np.zeros(6)
        self._b = np.array(params.viscous_friction) if config.friction else np.zeros(6)
        self._upper, self._lower = np.array(params.upper), np.array(params.lower)
        self._k_stop = np.array(params.end_stops.stiffness_nm_per_rad)
        self._b_stop = np.array(params.end_stops.damping_nms_per_rad)
        self._free = np.array([n not in config.locked_joints for n in params.joint_names])
        self._locked = not self._free.all()
        unknown = set(config.locked_joints) - set(params.joint_names)
        if unknown:
            raise ValueError(f"locked_joints names unknown joints {sorted(unknown)}")
        self._integrate = SCHEMES[config.scheme]
        # friction acts over the whole step: its displacement is h*dv for the semi-implicit
        # update and h*dv/2 (constant-force arc) for RK4
        self._friction_arc = 0.5 if config.scheme == "rk4" else 1.0
        self.disturbance: Disturbance = NO_DISTURBANCE
        q = np.zeros(6) if q0 is None else np.array(q0, dtype=float)
        v = np.zeros(6) if v0 is None else np.array(v0, dtype=float)
        for name, x in (("q0", q), ("v0", v)):
            if x.shape != (6,) or not np.all(np.isfinite(x)):
                raise ValueError(f"{name} must be 6 finite values, got {x!r}")
        v = np.where(self._free, v, 0.0)
        _freeze(q, v)
        self.state = PlantState(0, q, v)
        self._compiled = config.core == "compiled"
        if not self._compiled:
            self._reading = self._read(q, v)
        self._free_fc = np.where(self._free, self._fc, 0.0)
        self._coulomb = bool(self._fc.any())
        self._no_fault = np.zeros(6, bool)
        _freeze(self._no_fault)
        zeros = np.zeros(6)
        _freeze(zeros)
        self._last = _Last(
            acc=zeros,
            torque=zeros,
            voltage=zeros,
            current=zeros,
            back_emf=self.drive.torque(zeros, v, config.control_period_s).back_emf,
            friction=zeros,
            saturated=self._no_fault,
            faulted=self._no_fault,
        )
        _freeze(self._last.back_emf)
        if self._compiled:
            self._core = compiled_core(self, *self._reading_noise())
            self._measurement = self._compiled_measurement(0)

    # -- the compiled core -----------------------------------------------------------------
    def _reading_noise(self) -> tuple[np.ndarray | None, np.ndarray | None]:
        """The encoders' noise of a new reading, drawn as ``Encoders`` draws it (position
        first): the compiled core adds it before quantizing."""
        enc, rng = self.encoders, self.rng
        if rng is None:
            return None, None
        pos = rng.normal(0.0, 1.0, 6) * enc.position_noise_sd if enc.position_noise_sd is not None else None
        vel = rng.normal(0.0, 1.0, 6) * enc.velocity_noise_sd if enc.velocity_noise_sd is not None else None
        return pos, vel

    def _compiled_measurement(self, tick: int) -> Measurement:
        """The compiled core's present measurement, of tick ``tick``; the state with it."""
        values, flags = np.empty((10, 6)), np.empty((3, 6), bool)
        self._core.measurement(values, flags)
        _freeze(values, flags)
        p, vel, q, v, acc, torque, voltage, current, back_emf, friction = values
        saturated, at_limit, faulted = flags
        self.state = PlantState(tick, q, v)
        return Measurement(
            tick,
            tick * self.config.control_period_s,
            p,
            vel,
            q,
            v,
            acc,
            torque,
            voltage,
            current,
            back_emf,
            friction,
            saturated,
            at_limit,
            faulted,
        )

    def draw_noise(self, steps: int) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray | None]:
        """The torque, position and velocity noise of the next ``steps`` steps (steps x 6
        each, None for none), the numbers ``step`` would draw tick by tick, in its order."""
        enc = self.encoders
        sds = (self._torque_noise, enc.position_noise_sd, enc.velocity_noise_sd)
        drawn = [(i, sd) for i, sd in enumerate(sds) if sd is not None]
        if not drawn or self.rng is None:
            return None, None, None
        z = self.rng.normal(0.0, 1.0, (steps, 6 * len(drawn)))
        out: list[np.ndarray | None] = [None, None, None]
        for n, (i, sd) in enumerate(drawn):
            out[i] = z[:, 6 * n : 6 * n + 6] * sd
        return out[0], out[1], out[2]

    def run_servo_ticks(
        self,
        bank,
        count: int,
        reference: tuple[np.ndarray, np.ndarray, np.ndarray],
        add_velocity_term: bool,
        final_row: bool = False,
    ) -> list[np.ndarray]:
        """``count`` ticks of the paper's servos (a ddarm_core.ServoBank) and this plant,
        in the compiled core: at each tick the servos answer the present reading, then the
        plant steps (not after the last tick when ``final_row``). ``reference`` is the
        ticks' rows of the reference position, velocity and feedforward torque. Returns
        the tape's blocks (count x 6): position, velocity, true_position, true_velocity,
        feedforward, brake, saturated, voltage, torque."""
        if not self._compiled:
            raise RuntimeError("run_servo_ticks needs the compiled core")
        steps = count - 1 if final_row else count
        blocks = [np.empty((count, 6)) for _ in range(9)]
        noise = self.draw_noise(steps)
        position, velocity, torque = reference
        try:
            ddarm_core.run_ticks(
                self._core,
                bank,
                count,
                self.config.control_period_s,
                position,
                velocity,
                torque,
                add_velocity_term,
                *noise,
                blocks,
                final_row,
            )
        except FloatingPointError as e:
            raise FloatingPointError(f"plant state diverged after tick {self.state.tick}: {e}") from None
        self._measurement = self._compiled_measurement(self.state.tick + steps)
        return blocks

    def _step_compiled(self, u: np.ndarray, dt: float, faulted: np.ndarray | None) -> Measurement:
        rng, sd = self.rng, self._torque_noise
        noise = rng.normal(0.0, 1.0, 6) * sd if sd is not None and rng is not None else None
        position_noise, velocity_noise = self._reading_noise()
        try:
            self._core.step(u, dt, faulted, noise, position_noise, velocity_noise)
        except FloatingPointError as e:
            raise FloatingPointError(f"plant state diverged at tick {self.state.tick}: {e}") from None
        self._measurement = self._compiled_measurement(self.state.tick + 1)
        return self._measurement

    # -- measurement -----------------------------------------------------------------
    def _read(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The encoders' reading of a new state: the tick's noise is drawn here, once."""
        position = self.encoders.position(q)
        velocity = self.encoders.velocity(v)
        at_limit = ((q > self._upper) | (q < self._lower)) & self.config.end_stops
        _freeze(position, velocity, at_limit)
        return position, velocity, at_limit

    def measure(self) -> Measurement:
        """The sensors' view of the present state: no state change and no random draw, so
        asking again (a re-sent tick) gives the same reading."""
        if self._compiled:
            return self._measurement
        s = self.state
        last = self._last
        position, velocity, at_limit = self._reading
        return Measurement(
            s.tick,
            s.tick * self.config.control_period_s,
            position,
            velocity,
            s.q,
            s.v,
            last.acc,
            last.torque,
            last.voltage,
            last.current,
            last.back_emf,
            last.friction,
            last.saturated,
            at_limit,
            last.faulted,
        )

    # -- dynamics --------------------------------------------------------------------
    def _locked_accel_and_minv(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Accelerations and M^-1 with the locked joints held (3.4's single-link tests)."""
        f = self._free
        m = self.dynamics.mass_matrix(q)
        h = self.dynamics.bias(q, v)
        a = np.zeros(6)
        minv = np.zeros((6, 6))
        mff_inv = np.linalg.inv(m[np.ix_(f, f)])
        a[f] = mff_inv @ (tau[f] - h[f])
        minv[np.ix_(f, f)] = mff_inv
        return a, minv

    def step(self, u: ArrayLike, dt: float | None = None, faulted: np.ndarray | None = None) -> Measurement:
        """Hold amplifier inputs u (V) for one period and return the new measurement; joints
        ``faulted`` get the safe u = 0 (back-EMF braking only). The hot path of every run:
        arrays built once per step, nothing zero added, the state handed out read-only."""
        cfg = self.config
        dt = cfg.control_period_s if dt is None else float(dt)
        u = np.array(u, dtype=float)
        # the compiled core refuses a non-finite u itself (with this message)
        if u.shape != (6,) or (not self._compiled and not np.isfinite(u).all()):
            raise ValueError(f"u must be 6 finite voltages, got {u!r}")
        if self._compiled:
            if faulted is not None:
                faulted = np.asarray(faulted, dtype=bool)
                if faulted.shape != (6,):
                    raise ValueError(f"faulted must be 6 flags, got {faulted!r}")
            return self._step_compiled(u, dt, faulted)
        if faulted is None:
            faulted = self._no_fault
        else:
            faulted = np.array(faulted, dtype=bool)  # a copy: it is reported
            u = np.where(faulted, 0.0, u)
        drive = self.drive
        u_sat, in_sat = drive.limit_input(u)
        h = dt / cfg.substeps
        s = self.state
        q, v = s.q, s.v
        ext = None  # external joint torques: none unless a disturbance acts
        rng, sd = self.rng, self._torque_noise
        noise = rng.normal(0.0, 1.0, 6) * sd if sd is not None and rng is not None else None
        ku = drive.kstar * u_sat  # eq. (8)'s K* u, held over the period
        b = self._b
        torque_sum = friction_sum = current = back_emf = None
        sat_any = in_sat
        for _ in range(cfg.substeps):
            if not self.disturbance.is_zero:
                ext = self.disturbance.joint_torques(self.dynamics, q)
            # the stops can only act if a joint may reach one within this step
            reach = np.abs(v) * h * 2.0 + 1e-3
            stops = cfg.end_stops and bool(((self._upper - q) < reach).any() or ((q - self._lower) < reach).any())
            held = drive.torque(u_sat, v, h) if drive.electrical_state else None  # currents: states, held over h

            def accel(qq: np.ndarray, vv: np.ndarray) -> np.ndarray:
                tau = held.torque if held is not None else drive.torque_from(ku, vv)
                tau = tau + viscous_torque(vv, b)
                if ext is not None:
                    tau = tau + ext
                if noise is not None:
                    tau = tau + noise
                if stops:
                    tau = tau + end_stop_torque(qq, vv, self._lower, self._upper, self._k_stop, self._b_stop)[0]
                if self._locked:
                    return self._locked_accel_and_minv(qq, vv, tau)[0]
                return self.dynamics.forward(qq, vv, tau)

            out = held if held is not None else drive.torque(u_sat, v, h)
            q_new, v_new = self._integrate(q, v, h, accel)
            friction_tau = viscous_torque(v, b)
            if self._coulomb:
                minv = (
                    self.dynamics.inverse_mass_matrix(q)
                    if not self._locked
                    else self._locked_accel_and_minv(q, v, np.zeros(6))[1]
                )
                impulse, stuck = coulomb_impulse(v_new, minv, self._free_fc, h)
                dv = minv @ impulse
                q_new = q_new + self._friction_arc * h * dv
                v_new = v_new + dv
                if stuck.any():
                    v_new = np.where(stuck, 0.0, v_new)
                    q_new = np.where(stuck & (v == 0.0), q, q_new)  # stiction: no motion
                friction_tau = friction_tau + impulse / h
            if self._locked:
                v_new = np.where(self._free, v_new, 0.0)
                q_new = np.where(self._free, q_new, q)
            q, v = q_new, v_new
            # reported drive quantities: at the start of the step (what u produced there)
            sat_any = sat_any | out.saturated
            current, back_emf = out.current, out.back_emf
            torque_sum = out.torque if torque_sum is None else torque_sum + out.torque
            friction_sum = friction_tau if friction_sum is None else friction_sum + friction_tau
        if not (np.isfinite(q).all() and np.isfinite(v).all()):
            raise FloatingPointError(f"plant state diverged at tick {s.tick}: q={q}, v={v}")
        assert torque_sum is not None and friction_sum is not None and current is not None  # substeps >= 1
        assert back_emf is not None
        if cfg.substeps > 1:
            torque_sum, friction_sum = torque_sum / cfg.substeps, friction_sum / cfg.substeps
        last = _Last((v - s.v) / dt, torque_sum, u_sat, current, back_emf, friction_sum, sat_any, faulted)
        _freeze(q, v, *last)
        self._last = last
        self.state = PlantState(s.tick + 1, q, v)
        self._reading = self._read(q, v)
        return self.measure()

    def set_disturbance(self, disturbance: Disturbance) -> None:
        self.disturbance = disturbance
        if self._compiled:
            d = disturbance
            frame_id = -1
            if d.frame and any(d.force_n):
                frame_id = self.dynamics.model.getFrameId(d.frame)
                if frame_id >= self.dynamics.model.nframes:
                    raise KeyError(f"unknown frame {d.frame!r}")
            self._core.set_disturbance(
                not d.is_zero, frame_id, np.array(d.point_m), np.array(d.force_n), np.array(d.joint_torque_nm, float)
            )

    def energy(self) -> float:
        """Kinetic plus potential energy of the present state (J)."""
        s = self.state
        return self.dynamics.kinetic_energy(s.q, s.v) + self.dynamics.potential_energy(s.q)


def _opt(values: tuple[float, ...] | None) -> np.ndarray | None:
    return None if values is None else np.array(values, dtype=float)
