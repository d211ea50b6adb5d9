// The plant's tick, compiled: one control period of the arm with the command held.
//
// The readable formulation, and the oracle of this code's tests, is the Python core in
// ddarm_sim/ddarm_sim/plant/ (plant.py's Plant.step and the modules it composes: the
// drives, eqs. 4-9, drive.py; Coulomb and viscous friction, friction.py; the end stops,
// end_stops.py; the encoders, 5.1, encoder.py; RK4 and semi-implicit Euler,
// integrator.py). Each function below names the Python function it follows, and does its
// arithmetic in the same order, so a tick agrees with the Python tick to rounding.
// Noise is not drawn here: the caller passes the seeded numpy Generator's draws in.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Dense>
#include <pinocchio/multibody.hpp>

namespace ddarm_core {

using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;
using Mask = Eigen::Array<bool, Eigen::Dynamic, 1>;

// What the Python Plant derives from the data file and the PlantConfig, handed over
// once: the compiled core derives no number of its own.
struct PlantSpec {
  bool rk4 = true;  // false: semi-implicit Euler
  int substeps = 1;
  double friction_arc = 0.5;  // the Coulomb displacement's share of h*dv (plant.py)
  // drives (drive.py): per joint
  Vec kstar, c, u_limit, tau_limit;
  // per motor
  std::vector<int> joint_of_motor;
  Vec kt, ka, r, l, emf_kt;
  Vec emf_kt_first;  // per joint
  bool electrical_state = false;
  // friction and stops
  Vec b, free_fc, upper, lower, k_stop, b_stop;
  bool end_stops = true, coulomb = true;
  Mask free_joints;
  // encoders (encoder.py)
  Vec position_step, velocity_quantum, levels, full_scale;
  bool quantize_velocity = true;
};

// A disturbance (disturbance.py): joint torques plus a force at a point of a frame.
struct DisturbanceSpec {
  bool active = false;
  long frame_id = -1;  // -1: no point force
  Eigen::Vector3d point = Eigen::Vector3d::Zero(), force = Eigen::Vector3d::Zero();
  Vec joint_torque;
};

// One tick's results, the rows of plant.py's Measurement.
struct TickOut {
  Vec position, velocity, q, v, acc, torque, voltage, current, back_emf, friction;
  Mask saturated, at_limit, faulted;
};

class PlantTick {
 public:
  PlantTick(const std::string &model_archive, PlantSpec spec, const Vec &q0, const Vec &v0,
            const Vec &motor_current);

  // One period dt with the input u (V) held; ``faulted`` joints get u = 0. Noise vectors
  // are empty for none: torque_noise over the period, position/velocity noise of the new
  // reading. Fills ``out``; throws std::invalid_argument for a bad input and
  // DivergedError for a non-finite state (the state is then left as it was).
  void step(const Vec &u, double dt, const Mask *faulted, const Vec &torque_noise, const Vec &position_noise,
            const Vec &velocity_noise, TickOut &out);
  // The encoders' reading of the present state (Plant._read).
  void read(const Vec &position_noise, const Vec &velocity_noise, TickOut &out) const;

  void set_disturbance(const DisturbanceSpec &d) { disturbance_ = d; }
  void set_state(const Vec &q, const Vec &v);

  const Vec &q() const { return q_; }
  const Vec &v() const { return v_; }
  const Vec &motor_current() const { return current_m_; }
  const pinocchio::Model &model() const { return model_; }

  // The pieces, for the tests against their Python formulation.
  Vec forward(const Vec &q, const Vec &v, const Vec &tau);  // ArmDynamics.forward (aba)
  Mat inverse_mass_matrix(const Vec &q);                   // ArmDynamics.inverse_mass_matrix

 private:
  struct DriveOut {
    Vec torque, current, back_emf;
    Mask saturated;
  };
  void drive_torque(const Vec &u_sat, const Vec &qd, double h, DriveOut &out);  // DriveModel.torque
  Vec accel(const Vec &q, const Vec &v, const Vec &tau_base, const Vec *ext, const Vec *noise, bool stops);
  void locked_accel_and_minv(const Vec &q, const Vec &v, const Vec &tau, Vec *a, Mat *minv);
  Vec joint_torques(const Vec &q);  // Disturbance.joint_torques

  pinocchio::Model model_;
  pinocchio::Data data_;
  PlantSpec s_;
  DisturbanceSpec disturbance_;
  Vec q_, v_, current_m_;
  bool locked_;
  std::vector<int> free_index_;
};

class DivergedError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The Coulomb friction impulse of one step (friction.py's coulomb_impulse).
void coulomb_impulse(const Vec &v_free, const Mat &minv, const Vec &fc, double h, Vec &impulse, Mask &stuck);

// The bench's compiled RK4 floor: wall seconds of ``ticks`` bare ticks (gravity + PD, RK4
// over aba).
double floor_rk4(const std::string &archive, const Vec &q0, long ticks, double dt, const Vec &kp, const Vec &kd);

}  // namespace ddarm_core
