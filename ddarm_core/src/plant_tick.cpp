// The plant's tick, compiled (plant_tick.hpp says what it follows).
#include "plant_tick.hpp"

#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/serialization.hpp>

namespace ddarm_core {

namespace {

using RefC = Eigen::Ref<const Vec>;

// numpy's sign: 0 for +-0 (and NaN kept)
inline double np_sign(double x) { return x > 0 ? 1.0 : (x < 0 ? -1.0 : (x == 0 ? 0.0 : x)); }
// np.minimum(np.maximum(x, lo), hi)
inline double clip(double x, double lo, double hi) {
  double y = (x < lo) ? lo : x;
  return (hi < y) ? hi : y;
}

void require_size(const char *name, const Vec &x, long n) {
  if (x.size() != n) {
    std::ostringstream msg;
    msg << name << " needs " << n << " values, got " << x.size();
    throw std::invalid_argument(msg.str());
  }
}

void require_finite(const char *name, const Vec &x) {
  if (!x.allFinite()) {
    std::ostringstream msg;
    msg << name << " must be finite, got [" << x.transpose() << "]";
    throw std::invalid_argument(msg.str());
  }
}

// Pinocchio fills the upper triangle of M and of M^-1 (dynamics.py's _symmetric)
Mat symmetric(const Mat &upper) {
  Mat m = upper;
  for (long i = 0; i < m.rows(); ++i)
    for (long j = 0; j < i; ++j) m(i, j) = m(j, i);
  return m;
}

}  // namespace

PlantTick::PlantTick(const std::string &model_archive, PlantSpec spec, const Vec &q0, const Vec &v0,
                     const Vec &motor_current)
    : s_(std::move(spec)) {
  model_.loadFromString(model_archive);
  data_ = pinocchio::Data(model_);
  const long n = model_.nv;
  if (model_.nq != n) throw std::invalid_argument("the compiled core needs a model with nq == nv");
  for (auto [name, x] : {std::pair<const char *, const Vec *>{"kstar", &s_.kstar},
                         {"c", &s_.c},
                         {"u_limit", &s_.u_limit},
                         {"tau_limit", &s_.tau_limit},
                         {"emf_kt_first", &s_.emf_kt_first},
                         {"b", &s_.b},
                         {"free_fc", &s_.free_fc},
                         {"upper", &s_.upper},
                         {"lower", &s_.lower},
                         {"k_stop", &s_.k_stop},
                         {"b_stop", &s_.b_stop},
                         {"position_step", &s_.position_step},
                         {"velocity_quantum", &s_.velocity_quantum},
                         {"levels", &s_.levels},
                         {"full_scale", &s_.full_scale}})
    require_size(name, *x, n);
  const long motors = static_cast<long>(s_.joint_of_motor.size());
  for (auto [name, x] : {std::pair<const char *, const Vec *>{"kt", &s_.kt},
                         {"ka", &s_.ka},
                         {"r", &s_.r},
                         {"l", &s_.l},
                         {"emf_kt", &s_.emf_kt}})
    require_size(name, *x, motors);
  for (int j : s_.joint_of_motor)
    if (j < 0 || j >= n) throw std::invalid_argument("joint_of_motor names a joint the model lacks");
  if (s_.free_joints.size() != n) throw std::invalid_argument("free_joints needs one flag per joint");
  if (s_.substeps < 1) throw std::invalid_argument("substeps must be >= 1");
  locked_ = !s_.free_joints.all();
  for (long i = 0; i < n; ++i)
    if (s_.free_joints[i]) free_index_.push_back(static_cast<int>(i));
  require_size("motor_current", motor_current, motors);
  current_m_ = motor_current;
  set_state(q0, v0);
}

void PlantTick::set_state(const Vec &q, const Vec &v) {
  require_size("q", q, model_.nq);
  require_size("v", v, model_.nv);
  require_finite("q", q);
  require_finite("v", v);
  q_ = q;
  v_ = v;
}

Vec PlantTick::forward(const Vec &q, const Vec &v, const Vec &tau) {
  return pinocchio::aba<double, 0, pinocchio::JointCollectionDefaultTpl, RefC, RefC, RefC>(
      model_, data_, RefC(q), RefC(v), RefC(tau), pinocchio::Convention::LOCAL);
}

Mat PlantTick::inverse_mass_matrix(const Vec &q) {
  return symmetric(pinocchio::computeMinverse(model_, data_, q));
}

void PlantTick::locked_accel_and_minv(const Vec &q, const Vec &v, const Vec &tau, Vec *a, Mat *minv) {
  // Plant._locked_accel_and_minv: the free joints' block of M, the locked ones held
  const long n = model_.nv, nf = static_cast<long>(free_index_.size());
  Mat m = symmetric(pinocchio::crba<double, 0, pinocchio::JointCollectionDefaultTpl, RefC>(
      model_, data_, RefC(q), pinocchio::Convention::LOCAL));
  Mat mff(nf, nf);
  for (long i = 0; i < nf; ++i)
    for (long j = 0; j < nf; ++j) mff(i, j) = m(free_index_[i], free_index_[j]);
  Mat mff_inv = mff.inverse();
  if (a != nullptr) {
    Vec hb = pinocchio::nonLinearEffects<double, 0, pinocchio::JointCollectionDefaultTpl, RefC, RefC>(
        model_, data_, RefC(q), RefC(v));
    Vec rhs(nf);
    for (long i = 0; i < nf; ++i) rhs[i] = tau[free_index_[i]] - hb[free_index_[i]];
    Vec af = mff_inv * rhs;
    a->setZero(n);
    for (long i = 0; i < nf; ++i) (*a)[free_index_[i]] = af[i];
  }
  if (minv != nullptr) {
    minv->setZero(n, n);
    for (long i = 0; i < nf; ++i)
      for (long j = 0; j < nf; ++j) (*minv)(free_index_[i], free_index_[j]) = mff_inv(i, j);
  }
}

Vec PlantTick::joint_torques(const Vec &q) {
  Vec tau = disturbance_.joint_torque;
  if (disturbance_.frame_id >= 0 && !disturbance_.force.isZero(0.0)) {
    // ArmDynamics.point_jacobian: J_p = J_lin - [r]x J_ang, base axes, r the point in base axes
    const auto fid = static_cast<pinocchio::FrameIndex>(disturbance_.frame_id);
    pinocchio::framesForwardKinematics(model_, data_, q);
    pinocchio::Data::Matrix6x jac = pinocchio::Data::Matrix6x::Zero(6, model_.nv);
    pinocchio::computeFrameJacobian(model_, data_, q, fid, pinocchio::LOCAL_WORLD_ALIGNED, jac);
    Eigen::Vector3d r = data_.oMf[fid].rotation() * disturbance_.point;
    Eigen::Matrix3d skew;
    skew << 0.0, -r[2], r[1], r[2], 0.0, -r[0], -r[1], r[0], 0.0;
    Mat jp = jac.topRows(3) - skew * jac.bottomRows(3);
    tau += jp.transpose() * disturbance_.force;
  }
  return tau;
}

void PlantTick::drive_torque(const Vec &u_sat, const Vec &qd, double h, DriveOut &out) {
  const long n = model_.nv, motors = static_cast<long>(s_.joint_of_motor.size());
  Vec tau_raw = Vec::Zero(n);
  Vec current_m(motors);
  if (s_.electrical_state) {
    for (long m = 0; m < motors; ++m) {
      const int j = s_.joint_of_motor[m];
      const double drive_v = s_.ka[m] * u_sat[j] - s_.emf_kt[m] * qd[j];
      if (s_.l[m] > 0) {
        current_m_[m] = (current_m_[m] + h / s_.l[m] * drive_v) / (1.0 + h * s_.r[m] / s_.l[m]);
      } else {
        current_m_[m] = drive_v / s_.r[m];
      }
      current_m[m] = current_m_[m];
    }
    for (long m = 0; m < motors; ++m) tau_raw[s_.joint_of_motor[m]] += s_.kt[m] * current_m[m];
  } else {
    for (long i = 0; i < n; ++i) tau_raw[i] = s_.kstar[i] * u_sat[i] - s_.c[i] * qd[i];
    for (long m = 0; m < motors; ++m) {
      const int j = s_.joint_of_motor[m];
      current_m[m] = (s_.ka[m] * u_sat[j] - s_.emf_kt[m] * qd[j]) / s_.r[m];
    }
  }
  out.torque.resize(n);
  out.saturated.resize(n);
  for (long i = 0; i < n; ++i) {
    out.torque[i] = clip(tau_raw[i], -s_.tau_limit[i], s_.tau_limit[i]);
    out.saturated[i] = out.torque[i] != tau_raw[i];
  }
  out.current = Vec::Zero(n);
  for (long m = 0; m < motors; ++m) out.current[s_.joint_of_motor[m]] += current_m[m];
  out.back_emf = s_.emf_kt_first.cwiseProduct(qd);
}

Vec PlantTick::accel(const Vec &q, const Vec &v, const Vec &tau_base, const Vec *ext, const Vec *noise, bool stops) {
  // Plant.step's accel(): the torques in the order the Python sums them
  const long n = model_.nv;
  Vec tau = tau_base + (-s_.b).cwiseProduct(v);
  if (ext != nullptr) tau = tau + *ext;
  if (noise != nullptr) tau = tau + *noise;
  if (stops) {  // end_stops.py's end_stop_torque
    bool past = false;
    for (long i = 0; i < n; ++i) past = past || q[i] > s_.upper[i] || q[i] < s_.lower[i];
    if (past) {
      Vec t = Vec::Zero(n);
      for (long i = 0; i < n; ++i) {
        const double over = q[i] - s_.upper[i], under = q[i] - s_.lower[i];
        const bool hi = over > 0, lo = under < 0;
        double x = 0.0;
        if (hi) x = -s_.k_stop[i] * over - s_.b_stop[i] * (v[i] < 0.0 ? 0.0 : v[i]);
        if (lo) x = -s_.k_stop[i] * under - s_.b_stop[i] * (v[i] > 0.0 ? 0.0 : v[i]);
        if (hi) x = (0.0 < x) ? 0.0 : x;
        else if (lo) x = (x < 0.0) ? 0.0 : x;
        t[i] = x;
      }
      tau = tau + t;
    }
  }
  if (locked_) {
    Vec a;
    locked_accel_and_minv(q, v, tau, &a, nullptr);
    return a;
  }
  return forward(q, v, tau);
}

void PlantTick::step(const Vec &u_in, double dt, const Mask *faulted, const Vec &torque_noise,
                     const Vec &position_noise, const Vec &velocity_noise, TickOut &out) {
  const long n = model_.nv;
  require_size("u", u_in, n);
  if (!u_in.allFinite()) {
    std::ostringstream msg;
    msg << "u must be " << n << " finite voltages, got [" << u_in.transpose() << "]";
    throw std::invalid_argument(msg.str());
  }
  if (!(dt > 0) || !std::isfinite(dt)) throw std::invalid_argument("dt must be > 0 and finite");
  if (faulted != nullptr && faulted->size() != n) throw std::invalid_argument("faulted needs one flag per joint");
  for (const Vec *x : {&torque_noise, &position_noise, &velocity_noise})
    if (x->size() != 0) {
      require_size("noise", *x, n);
      require_finite("noise", *x);
    }
  Vec u = u_in;
  if (faulted != nullptr)
    for (long i = 0; i < n; ++i)
      if ((*faulted)[i]) u[i] = 0.0;
  Vec u_sat(n);
  Mask sat_any(n);
  for (long i = 0; i < n; ++i) {
    u_sat[i] = clip(u[i], -s_.u_limit[i], s_.u_limit[i]);
    sat_any[i] = u_sat[i] != u[i];
  }
  const double h = dt / s_.substeps;
  const Vec current_before = current_m_;
  Vec q = q_, v = v_;
  const Vec *noise = torque_noise.size() ? &torque_noise : nullptr;
  const Vec ku = s_.kstar.cwiseProduct(u_sat);
  Vec torque_sum, friction_sum, current, back_emf;
  DriveOut held, drive_out;
  for (int step = 0; step < s_.substeps; ++step) {
    Vec ext;
    if (disturbance_.active) ext = joint_torques(q);
    const Vec *ext_p = disturbance_.active ? &ext : nullptr;
    bool stops = false;
    if (s_.end_stops)
      for (long i = 0; i < n; ++i) {
        const double reach = std::abs(v[i]) * h * 2.0 + 1e-3;
        stops = stops || (s_.upper[i] - q[i]) < reach || (q[i] - s_.lower[i]) < reach;
      }
    if (s_.electrical_state) drive_torque(u_sat, v, h, held);  // currents: states, held over h
    auto tau_of = [&](const Vec &vv) -> Vec {
      if (s_.electrical_state) return held.torque;
      Vec t(n);  // DriveModel.torque_from
      for (long i = 0; i < n; ++i) t[i] = clip(ku[i] - s_.c[i] * vv[i], -s_.tau_limit[i], s_.tau_limit[i]);
      return t;
    };
    auto f = [&](const Vec &qq, const Vec &vv) { return accel(qq, vv, tau_of(vv), ext_p, noise, stops); };
    if (s_.electrical_state) drive_out = held;
    else drive_torque(u_sat, v, h, drive_out);
    Vec q_new, v_new;
    if (s_.rk4) {  // integrator.py's rk4
      const Vec a1 = f(q, v);
      const double hh = 0.5 * h;
      const Vec q2 = q + hh * v, v2 = v + hh * a1;
      const Vec a2 = f(q2, v2);
      const Vec q3 = q + hh * v2, v3 = v + hh * a2;
      const Vec a3 = f(q3, v3);
      const Vec q4 = q + h * v3, v4 = v + h * a3;
      const Vec a4 = f(q4, v4);
      const double h6 = h / 6.0;
      q_new = q + h6 * (((v + 2.0 * v2) + 2.0 * v3) + v4);
      v_new = v + h6 * (((a1 + 2.0 * a2) + 2.0 * a3) + a4);
    } else {  // semi_implicit_euler
      v_new = v + h * f(q, v);
      q_new = q + h * v_new;
    }
    Vec friction_tau = (-s_.b).cwiseProduct(v);
    if (s_.coulomb) {
      Mat minv;
      if (locked_) locked_accel_and_minv(q, v, Vec::Zero(n), nullptr, &minv);
      else minv = inverse_mass_matrix(q);
      Vec impulse;
      Mask stuck;
      coulomb_impulse(v_new, minv, s_.free_fc, h, impulse, stuck);
      const Vec dv = minv * impulse;
      q_new = q_new + (s_.friction_arc * h) * dv;
      v_new = v_new + dv;
      for (long i = 0; i < n; ++i)
        if (stuck[i]) {
          if (v[i] == 0.0) q_new[i] = q[i];  // stiction: no motion
          v_new[i] = 0.0;
        }
      friction_tau = friction_tau + impulse / h;
    }
    if (locked_)
      for (long i = 0; i < n; ++i)
        if (!s_.free_joints[i]) {
          v_new[i] = 0.0;
          q_new[i] = q[i];
        }
    q = q_new;
    v = v_new;
    // reported drive quantities: at the start of the step (what u produced there)
    sat_any = sat_any || drive_out.saturated;
    current = drive_out.current;
    back_emf = drive_out.back_emf;
    torque_sum = step == 0 ? drive_out.torque : Vec(torque_sum + drive_out.torque);
    friction_sum = step == 0 ? friction_tau : Vec(friction_sum + friction_tau);
  }
  if (!(q.allFinite() && v.allFinite())) {
    current_m_ = current_before;
    std::ostringstream msg;
    msg << "plant state diverged: q=[" << q.transpose() << "], v=[" << v.transpose() << "]";
    throw DivergedError(msg.str());
  }
  if (s_.substeps > 1) {
    torque_sum = torque_sum / s_.substeps;
    friction_sum = friction_sum / s_.substeps;
  }
  out.acc = (v - v_) / dt;
  out.torque = torque_sum;
  out.voltage = u_sat;
  out.current = current;
  out.back_emf = back_emf;
  out.friction = friction_sum;
  out.saturated = sat_any;
  out.faulted = faulted != nullptr ? *faulted : Mask::Constant(n, false);
  q_ = q;
  v_ = v;
  read(position_noise, velocity_noise, out);
}

void PlantTick::read(const Vec &position_noise, const Vec &velocity_noise, TickOut &out) const {
  const long n = model_.nv;
  out.q = q_;
  out.v = v_;
  out.position.resize(n);
  out.velocity.resize(n);
  out.at_limit.resize(n);
  for (long i = 0; i < n; ++i) {
    const double q = position_noise.size() ? q_[i] + position_noise[i] : q_[i];
    out.position[i] = std::nearbyint(q / s_.position_step[i]) * s_.position_step[i];  // np.round: half to even
    const double qd = velocity_noise.size() ? v_[i] + velocity_noise[i] : v_[i];
    if (!s_.quantize_velocity) {
      out.velocity[i] = clip(qd, -s_.full_scale[i], s_.full_scale[i]);
    } else {
      const double fl = std::floor(std::abs(qd) / s_.velocity_quantum[i]);
      const double levels = (s_.levels[i] < fl) ? s_.levels[i] : fl;
      out.velocity[i] = np_sign(qd) * levels * s_.velocity_quantum[i];
    }
    out.at_limit[i] = ((q_[i] > s_.upper[i]) || (q_[i] < s_.lower[i])) && s_.end_stops;
  }
}

void coulomb_impulse(const Vec &v_free, const Mat &minv, const Vec &fc, double h, Vec &impulse, Mask &stuck) {
  // friction.py's coulomb_impulse: the impulse of maximal dissipation, joints sticking or
  // sliding at the full bound, by a small active-set solve
  const long n = v_free.size();
  const Vec bound = h * fc;
  impulse.resize(n);
  for (long i = 0; i < n; ++i) impulse[i] = -bound[i] * np_sign(v_free[i]);
  const Vec reach = minv.cwiseAbs() * bound;
  Mask near(n);
  for (long i = 0; i < n; ++i) near[i] = std::abs(v_free[i]) <= reach[i] && bound[i] > 0;
  stuck = near;
  if (!near.any()) return;
  Mask &stick = stuck;
  for (long iter = 0; iter < 2 * n + 1; ++iter) {
    if (stick.all()) {
      impulse = minv.partialPivLu().solve(-v_free);
    } else if (stick.any()) {
      std::vector<long> s, rest;
      for (long i = 0; i < n; ++i) (stick[i] ? s : rest).push_back(i);
      const long ns = static_cast<long>(s.size()), nr = static_cast<long>(rest.size());
      Mat a(ns, ns);
      Vec rhs(ns);
      for (long i = 0; i < ns; ++i) {
        double acc = 0.0;
        for (long j = 0; j < nr; ++j) acc += minv(s[i], rest[j]) * impulse[rest[j]];
        rhs[i] = -(v_free[s[i]] + acc);
        for (long j = 0; j < ns; ++j) a(i, j) = minv(s[i], s[j]);
      }
      const Vec x = a.partialPivLu().solve(rhs);
      for (long i = 0; i < ns; ++i) impulse[s[i]] = x[i];
    }
    bool changed = false;
    long worst = -1;
    double worst_ratio = 0.0;
    for (long i = 0; i < n; ++i)
      if (stick[i] && std::abs(impulse[i]) > bound[i] * (1.0 + 1e-12)) {
        const double ratio = std::abs(impulse[i]) / std::max(bound[i], 1e-300);
        if (worst < 0 || ratio > worst_ratio) worst = i, worst_ratio = ratio;
      }
    if (worst >= 0) {
      // the joint that most exceeds its friction bound slides at the bound
      impulse[worst] = np_sign(impulse[worst]) * bound[worst];
      stick[worst] = false;
      changed = true;
    } else {
      const Vec v = v_free + minv * impulse;
      for (long i = 0; i < n; ++i)
        if (near[i] && !stick[i] && impulse[i] * v[i] > 0) {  // friction pushing along the motion
          stick[i] = true;
          changed = true;
        }
    }
    if (!changed) break;
  }
}

// The bench's "compiled RK4 floor" (tests/bench/bench_graph.py): the bare loop of its
// Python floors in C++, gravity + PD torque held over each tick, RK4 over aba, nothing
// else. Returns the wall seconds of ``ticks`` ticks.
double floor_rk4(const std::string &archive, const Vec &q0, long ticks, double dt, const Vec &kp, const Vec &kd) {
  pinocchio::Model model;
  model.loadFromString(archive);
  pinocchio::Data data(model);
  if (q0.size() != model.nq || kp.size() != model.nv || kd.size() != model.nv)
    throw std::invalid_argument("floor_rk4: one value per joint");
  auto aba = [&](const Vec &q, const Vec &v, const Vec &tau) -> Vec {
    return pinocchio::aba<double, 0, pinocchio::JointCollectionDefaultTpl, RefC, RefC, RefC>(
        model, data, RefC(q), RefC(v), RefC(tau), pinocchio::Convention::LOCAL);
  };
  Vec q = q0, v = Vec::Zero(model.nv);
  const Vec q_ref = q0;
  const auto t0 = std::chrono::steady_clock::now();
  for (long k = 0; k < ticks; ++k) {
    const Vec tau = pinocchio::computeGeneralizedGravity(model, data, q) + kp.cwiseProduct(q_ref - q) - kd.cwiseProduct(v);
    const double hh = 0.5 * dt;
    const Vec a1 = aba(q, v, tau);
    const Vec q2 = q + hh * v, v2 = v + hh * a1;
    const Vec a2 = aba(q2, v2, tau);
    const Vec q3 = q + hh * v2, v3 = v + hh * a2;
    const Vec a3 = aba(q3, v3, tau);
    const Vec q4 = q + dt * v3, v4 = v + dt * a3;
    const Vec a4 = aba(q4, v4, tau);
    q = q + dt / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4);
    v = v + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
  }
  if (!q.allFinite()) throw std::runtime_error("floor_rk4 diverged");
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace ddarm_core
