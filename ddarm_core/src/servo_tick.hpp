// The servo law's tick, compiled: Fig. 3's per-joint law, eqs. (19)-(20), with the speed
// limit's brake (5.3) and the phase-lag compensator (7.1).
//
// The readable formulation, and the oracle of this code's tests, is the Python law in
// ddarm_control/ddarm_control/: servo.py (ServoLaw.step, feedforward_voltage),
// speed_limit.py (SpeedLimit.feedback) and lag_compensator.py (output, next_state). The
// arithmetic here is scalar IEEE double in the Python's order, with the same libm exp,
// so a compiled tick gives the Python law's bits.
#pragma once

#include <cmath>

namespace ddarm_core {

// One joint's ServoConfig, as numbers.
struct ServoSpec {
  double kp = 0, kv = 0, kstar = 1, back_emf_damping = 0, input_limit = 0, position_signal_limit = 0;
  // the speed limit (SpeedLimit)
  double brake_kv = 0, brake_speed = INFINITY, brake_factor = 1, lookahead_periods = 0, quantum = 0;
  // the lag compensator (LagCompensator); has_lag false: none
  bool has_lag = false;
  double lag_zero = 0, lag_ratio = 10;
};

struct ServoState {
  double lag_state = 0.0;
  bool has_last_velocity = false;
  double last_velocity = 0.0;
};

struct ServoOut {
  double voltage, feedforward, error;
  bool brake_active, saturated;
};

// ServoLaw.feedforward_voltage: u_ff = (tau_r + [Kv* theta'_r]) / K*
inline double feedforward_voltage(const ServoSpec &c, double tau_ff, double velocity_ref, bool add_velocity_term) {
  const double kv_star = c.back_emf_damping + c.kstar * c.kv;
  const double tau = tau_ff + (add_velocity_term ? kv_star * velocity_ref : 0.0);
  return tau / c.kstar;
}

// ServoLaw.step: u = Kp C_lag(e) - f_brake(theta'_m) + u_ff; updates ``state``
inline ServoOut servo_step(const ServoSpec &c, ServoState &state, double position_ref, double position,
                           double velocity, double u_ff, double dt) {
  const double error = position_ref - position;
  const double pole = c.lag_zero / c.lag_ratio;
  const double shaped = c.has_lag ? error + (c.lag_zero - pole) * state.lag_state : error;
  double position_term = c.kp * shaped;
  position_term = (position_term < -c.position_signal_limit) ? -c.position_signal_limit : position_term;  // max
  position_term = (c.position_signal_limit < position_term) ? c.position_signal_limit : position_term;    // min
  // SpeedLimit.feedback (and .predicted)
  double excess;
  if (!state.has_last_velocity) {
    excess = std::abs(velocity) - c.brake_speed;
  } else {
    double change = std::abs(velocity - state.last_velocity) - c.quantum;
    change = (change < 0.0) ? 0.0 : change;
    excess = (std::abs(velocity) + c.lookahead_periods * change) - c.brake_speed;
  }
  double velocity_term;
  bool brake = false;
  if (!(excess > 0)) {
    velocity_term = c.brake_kv * velocity;
  } else {
    velocity_term = c.brake_kv * velocity + std::copysign(c.brake_kv * (c.brake_factor - 1.0) * excess, velocity);
    brake = true;
  }
  const double u = position_term - velocity_term + u_ff;
  const bool saturated = std::abs(u) > c.input_limit;
  if (c.has_lag && !(saturated && u * error > 0)) {  // anti-windup
    const double a = std::exp(-pole * dt);
    state.lag_state = a * state.lag_state + (1.0 - a) / pole * error;
  }
  state.has_last_velocity = true;
  state.last_velocity = velocity;
  return ServoOut{u, u_ff, error, brake, saturated};
}

}  // namespace ddarm_core
