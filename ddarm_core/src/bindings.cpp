// The Python module ddarm_core._core: the compiled plant tick, the servo law's tick and
// the loop of ``ddarm simulate`` that runs both for a block of ticks.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/variant.h>
#include <nanobind/stl/vector.h>

#include <cmath>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "joint_servo.hpp"
#include "plant_tick.hpp"
#include "servo_tick.hpp"

namespace nb = nanobind;
using namespace ddarm_core;

namespace {

using Values = nb::ndarray<double, nb::numpy, nb::shape<10, -1>, nb::c_contig, nb::device::cpu>;
using Flags = nb::ndarray<bool, nb::numpy, nb::shape<3, -1>, nb::c_contig, nb::device::cpu>;
using Block = nb::ndarray<double, nb::numpy, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using ConstBlock = nb::ndarray<const double, nb::numpy, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using Column = nb::ndarray<const double, nb::ndim<1>, nb::device::cpu>;

std::vector<double> copy_of(const Column &c) {
  std::vector<double> out(c.shape(0));
  for (size_t i = 0; i < out.size(); ++i) out[i] = c(i);
  return out;
}

// JointServoCore.answer for Python: a code of Answer but COMMAND, or the command's fields
// in joint_servo.py's Command order
using CommandTuple = std::tuple<long long, double, double, double, bool, bool, double, double, long long>;
using Answered = std::variant<int, CommandTuple>;

CommandTuple command_tuple(const JointCommand &c) {
  return {c.tick,      c.voltage, c.feedforward, c.error, c.brake_active, c.saturated, c.reference_position,
          c.lag_state, c.reference_id};
}

// The rows of a measurement, in plant.py's Measurement order.
enum Row { POSITION, VELOCITY, Q, V, ACC, TORQUE, VOLTAGE, CURRENT, BACK_EMF, FRICTION };
enum FlagRow { SATURATED, AT_LIMIT, FAULTED };

void put(const TickOut &m, Values &values, Flags &flags) {
  const long n = m.q.size();
  if (static_cast<long>(values.shape(1)) != n || static_cast<long>(flags.shape(1)) != n)
    throw std::invalid_argument("the output buffers need one column per joint");
  double *d = values.data();
  const Vec *rows[] = {&m.position, &m.velocity, &m.q,      &m.v,        &m.acc,
                       &m.torque,   &m.voltage,  &m.current, &m.back_emf, &m.friction};
  for (int r = 0; r < 10; ++r)
    for (long i = 0; i < n; ++i) d[r * n + i] = (*rows[r])[i];
  bool *f = flags.data();
  const Mask *frows[] = {&m.saturated, &m.at_limit, &m.faulted};
  for (int r = 0; r < 3; ++r)
    for (long i = 0; i < n; ++i) f[r * n + i] = (*frows[r])[i];
}

Vec vec_or_empty(const std::optional<Vec> &x) { return x ? *x : Vec(); }

// JointServoCore.answer's code for a joint whose reading is not finite: its node refuses it
constexpr int NOT_FINITE = -1;

// Several joints' JointServoCore answering one state in one call (joint_servo.py's
// CompiledServos, a composed servos process): for each, what its answer() gives (a code),
// a new command as its JointCommand bytes (command_bytes), NOT_FINITE for a reading that
// is not finite (not answered), or the message of the error its answer raised.
class ComposedServos {
 public:
  ComposedServos(std::vector<nb::object> servos, std::vector<long> columns, std::vector<CommandLayout> layouts)
      : servos_(std::move(servos)), columns_(std::move(columns)), layouts_(std::move(layouts)) {
    if (servos_.size() != columns_.size() || servos_.size() != layouts_.size())
      throw std::invalid_argument("one column and one command layout per servo");
    if (!little_endian_host()) throw std::runtime_error("the commands' bytes are written for a little-endian host");
    for (const auto &l : layouts_)
      if (l.bytes.size() < 4 || l.bytes[1] != 1) throw std::invalid_argument("a command template that is not CDR_LE");
    for (auto &s : servos_) cores_.push_back(nb::cast<JointServoCore *>(s));
  }

  nb::list answer(long long tick, int32_t sec, uint32_t nanosec, const Column &position, const Column &velocity) {
    nb::list out;
    for (size_t i = 0; i < cores_.size(); ++i) {
      const long c = columns_[i];
      if (c < 0 || c >= static_cast<long>(position.shape(0)) || c >= static_cast<long>(velocity.shape(0)))
        throw std::out_of_range("a servo's column beyond the state's readings");
      const double p = position(c), v = velocity(c);
      if (!std::isfinite(p) || !std::isfinite(v)) {
        out.append(NOT_FINITE);
        continue;
      }
      Answer a;
      try {
        a = cores_[i]->answer(tick, p, v);
      } catch (const std::exception &e) {
        out.append(nb::str(e.what()));
        continue;
      }
      if (a == Answer::COMMAND) {
        const std::string b = command_bytes(layouts_[i], sec, nanosec, cores_[i]->answered());
        out.append(nb::bytes(b.data(), b.size()));
      } else {
        out.append(static_cast<int>(a));
      }
    }
    return out;
  }

 private:
  std::vector<nb::object> servos_;  // keeps the cores alive
  std::vector<JointServoCore *> cores_;
  std::vector<long> columns_;
  std::vector<CommandLayout> layouts_;
};

// The plant with its present measurement (what Plant.measure reports).
struct Plant {
  PlantTick tick;
  TickOut now;

  Plant(const std::string &archive, const PlantSpec &spec, const Vec &q0, const Vec &v0, const Vec &current,
        const std::optional<Vec> &position_noise, const std::optional<Vec> &velocity_noise)
      : tick(archive, spec, q0, v0, current) {
    const long n = q0.size();
    now.acc = now.torque = now.voltage = now.current = now.friction = Vec::Zero(n);
    now.back_emf = spec.emf_kt_first.cwiseProduct(v0);
    now.saturated = now.faulted = Mask::Constant(n, false);
    tick.read(vec_or_empty(position_noise), vec_or_empty(velocity_noise), now);
  }

  void step(const Vec &u, double dt, const std::optional<Mask> &faulted, const std::optional<Vec> &torque_noise,
            const std::optional<Vec> &position_noise, const std::optional<Vec> &velocity_noise) {
    TickOut out;
    tick.step(u, dt, faulted ? &*faulted : nullptr, vec_or_empty(torque_noise), vec_or_empty(position_noise),
              vec_or_empty(velocity_noise), out);
    now = std::move(out);
  }
};

// The servos of the joints a process serves, with their states (JointServo's law part).
struct ServoBank {
  std::vector<ServoSpec> specs;
  std::vector<int> joints;
  std::vector<ServoState> states;
  ServoBank(std::vector<ServoSpec> s, std::vector<int> j) : specs(std::move(s)), joints(std::move(j)) {
    if (specs.size() != joints.size()) throw std::invalid_argument("one servo spec per joint");
    states.resize(specs.size());
  }
};

void require_columns(const ConstBlock &b, long n, const char *name) {
  if (static_cast<long>(b.shape(1)) != n) {
    std::ostringstream msg;
    msg << name << " needs " << n << " columns, got " << b.shape(1);
    throw std::invalid_argument(msg.str());
  }
}

// ``ddarm simulate``'s loop for ``count`` ticks from the plant's present tick: at each,
// the servos answer the present reading, the tape row is written, the plant steps
// (runs/simulate.py's loop, for the joints the paper's servo serves). The
// reference, feedforward torques and noise draws come one row per tick; ``tape`` holds
// the per-tick outputs (position, velocity, true_position, true_velocity, feedforward,
// brake, saturated, voltage, torque), each count x n.
void run_ticks(Plant &plant, ServoBank &bank, long count, double period, const ConstBlock &ref_position,
               const ConstBlock &ref_velocity, const ConstBlock &ff_torque, bool add_velocity_term,
               const std::optional<ConstBlock> &torque_noise, const std::optional<ConstBlock> &position_noise,
               const std::optional<ConstBlock> &velocity_noise, std::vector<Block> tape, bool final_row) {
  const long n = plant.now.q.size();
  if (tape.size() != 9) throw std::invalid_argument("run_ticks needs 9 tape blocks");
  for (const ConstBlock *b : {&ref_position, &ref_velocity, &ff_torque}) {
    if (static_cast<long>(b->shape(0)) < count) throw std::invalid_argument("an input block has too few rows");
    require_columns(*b, n, "an input block");
  }
  const long steps = final_row ? count - 1 : count;
  for (const auto *b : {&torque_noise, &position_noise, &velocity_noise})
    if (*b) {
      if (static_cast<long>((*b)->shape(0)) < steps) throw std::invalid_argument("a noise block has too few rows");
      require_columns(**b, n, "a noise block");
    }
  for (const Block &b : tape)
    if (static_cast<long>(b.shape(0)) < count || static_cast<long>(b.shape(1)) != n)
      throw std::invalid_argument("a tape block has the wrong shape");
  Vec u(n), tn(0), pn(0), vn(0);
  if (torque_noise) tn.resize(n);
  if (position_noise) pn.resize(n);
  if (velocity_noise) vn.resize(n);
  for (long row = 0; row < count; ++row) {
    const TickOut &m = plant.now;
    const double *rp = ref_position.data() + row * n;
    const double *rv = ref_velocity.data() + row * n;
    const double *ff = ff_torque.data() + row * n;
    double *out[9];
    for (int f = 0; f < 9; ++f) out[f] = tape[f].data() + row * n;
    u.setZero();
    for (long i = 0; i < n; ++i) out[4][i] = out[5][i] = out[6][i] = 0.0;
    for (size_t s = 0; s < bank.joints.size(); ++s) {
      const int i = bank.joints[s];
      const ServoSpec &spec = bank.specs[s];
      const double u_ff = feedforward_voltage(spec, ff[i], rv[i], add_velocity_term);
      const ServoOut o = servo_step(spec, bank.states[s], rp[i], m.position[i], m.velocity[i], u_ff, period);
      u[i] = o.voltage;
      out[4][i] = o.feedforward;
      out[5][i] = o.brake_active ? 1.0 : 0.0;
      out[6][i] = o.saturated ? 1.0 : 0.0;
    }
    for (long i = 0; i < n; ++i) {
      out[0][i] = m.position[i];
      out[1][i] = m.velocity[i];
      out[2][i] = m.q[i];
      out[3][i] = m.v[i];
    }
    if (final_row && row == count - 1) {  // the run's last tick: answered, never applied
      for (long i = 0; i < n; ++i) out[7][i] = out[8][i] = NAN;
      break;
    }
    if (torque_noise) tn = Eigen::Map<const Vec>(torque_noise->data() + row * n, n);
    if (position_noise) pn = Eigen::Map<const Vec>(position_noise->data() + row * n, n);
    if (velocity_noise) vn = Eigen::Map<const Vec>(velocity_noise->data() + row * n, n);
    TickOut next;
    plant.tick.step(u, period, nullptr, tn, pn, vn, next);
    plant.now = std::move(next);
    for (long i = 0; i < n; ++i) {
      out[7][i] = plant.now.voltage[i];
      out[8][i] = plant.now.torque[i];
    }
  }
}

}  // namespace

NB_MODULE(_core, m) {
  m.doc() = "DDArm's compiled core: the plant's tick and the servo law's tick (see ddarm_core's README)";
  nb::exception<DivergedError>(m, "DivergedError", PyExc_FloatingPointError);

  nb::class_<PlantSpec>(m, "PlantSpec")
      .def(nb::init<>())
      .def_rw("rk4", &PlantSpec::rk4)
      .def_rw("substeps", &PlantSpec::substeps)
      .def_rw("friction_arc", &PlantSpec::friction_arc)
      .def_rw("kstar", &PlantSpec::kstar)
      .def_rw("c", &PlantSpec::c)
      .def_rw("u_limit", &PlantSpec::u_limit)
      .def_rw("tau_limit", &PlantSpec::tau_limit)
      .def_rw("joint_of_motor", &PlantSpec::joint_of_motor)
      .def_rw("kt", &PlantSpec::kt)
      .def_rw("ka", &PlantSpec::ka)
      .def_rw("r", &PlantSpec::r)
      .def_rw("l", &PlantSpec::l)
      .def_rw("emf_kt", &PlantSpec::emf_kt)
      .def_rw("emf_kt_first", &PlantSpec::emf_kt_first)
      .def_rw("electrical_state", &PlantSpec::electrical_state)
      .def_rw("b", &PlantSpec::b)
      .def_rw("free_fc", &PlantSpec::free_fc)
      .def_rw("upper", &PlantSpec::upper)
      .def_rw("lower", &PlantSpec::lower)
      .def_rw("k_stop", &PlantSpec::k_stop)
      .def_rw("b_stop", &PlantSpec::b_stop)
      .def_rw("end_stops", &PlantSpec::end_stops)
      .def_rw("coulomb", &PlantSpec::coulomb)
      .def_rw("free_joints", &PlantSpec::free_joints)
      .def_rw("position_step", &PlantSpec::position_step)
      .def_rw("velocity_quantum", &PlantSpec::velocity_quantum)
      .def_rw("levels", &PlantSpec::levels)
      .def_rw("full_scale", &PlantSpec::full_scale)
      .def_rw("quantize_velocity", &PlantSpec::quantize_velocity);

  nb::class_<Plant>(m, "PlantCore")
      .def(nb::init<const std::string &, const PlantSpec &, const Vec &, const Vec &, const Vec &,
                    const std::optional<Vec> &, const std::optional<Vec> &>(),
           nb::arg("model_archive"), nb::arg("spec"), nb::arg("q0"), nb::arg("v0"), nb::arg("motor_current"),
           nb::arg("position_noise").none(), nb::arg("velocity_noise").none())
      .def("step", &Plant::step, nb::arg("u"), nb::arg("dt"), nb::arg("faulted").none(),
           nb::arg("torque_noise").none(), nb::arg("position_noise").none(), nb::arg("velocity_noise").none(),
           "One period with u held; the new measurement is then ``measurement``'s")
      .def(
          "measurement", [](const Plant &p, Values values, Flags flags) { put(p.now, values, flags); },
          nb::arg("values"), nb::arg("flags"), "The present measurement into a (10, n) float and a (3, n) bool array")
      .def("set_state", [](Plant &p, const Vec &q, const Vec &v) { p.tick.set_state(q, v); })
      .def(
          "set_disturbance",
          [](Plant &p, bool active, long frame_id, const Eigen::Vector3d &point, const Eigen::Vector3d &force,
             const Vec &joint_torque) {
            if (joint_torque.size() != p.now.q.size()) throw std::invalid_argument("joint_torque: one per joint");
            if (frame_id >= static_cast<long>(p.tick.model().nframes)) throw std::invalid_argument("unknown frame");
            DisturbanceSpec d;
            d.active = active;
            d.frame_id = frame_id;
            d.point = point;
            d.force = force;
            d.joint_torque = joint_torque;
            p.tick.set_disturbance(d);
          },
          nb::arg("active"), nb::arg("frame_id"), nb::arg("point"), nb::arg("force"), nb::arg("joint_torque"))
      .def_prop_ro("motor_current", [](const Plant &p) { return p.tick.motor_current(); })
      .def("forward", [](Plant &p, const Vec &q, const Vec &v, const Vec &tau) { return p.tick.forward(q, v, tau); })
      .def("inverse_mass_matrix", [](Plant &p, const Vec &q) { return p.tick.inverse_mass_matrix(q); });

  m.def(
      "coulomb_impulse",
      [](const Vec &v_free, const Mat &minv, const Vec &fc, double h) {
        if (minv.rows() != v_free.size() || minv.cols() != v_free.size() || fc.size() != v_free.size())
          throw std::invalid_argument("coulomb_impulse: shapes differ");
        Vec impulse;
        Mask stuck;
        coulomb_impulse(v_free, minv, fc, h, impulse, stuck);
        return std::make_tuple(impulse, Eigen::Array<bool, Eigen::Dynamic, 1>(stuck));
      },
      nb::arg("v_free"), nb::arg("minv"), nb::arg("fc"), nb::arg("h"));

  nb::class_<ServoSpec>(m, "ServoSpec")
      .def(nb::init<>())
      .def_rw("kp", &ServoSpec::kp)
      .def_rw("kv", &ServoSpec::kv)
      .def_rw("kstar", &ServoSpec::kstar)
      .def_rw("back_emf_damping", &ServoSpec::back_emf_damping)
      .def_rw("input_limit", &ServoSpec::input_limit)
      .def_rw("position_signal_limit", &ServoSpec::position_signal_limit)
      .def_rw("brake_kv", &ServoSpec::brake_kv)
      .def_rw("brake_speed", &ServoSpec::brake_speed)
      .def_rw("brake_factor", &ServoSpec::brake_factor)
      .def_rw("lookahead_periods", &ServoSpec::lookahead_periods)
      .def_rw("quantum", &ServoSpec::quantum)
      .def_rw("has_lag", &ServoSpec::has_lag)
      .def_rw("lag_zero", &ServoSpec::lag_zero)
      .def_rw("lag_ratio", &ServoSpec::lag_ratio);

  m.def(
      "servo_step",
      [](const ServoSpec &spec, double lag_state, std::optional<double> last_velocity, double position_ref,
         double position, double velocity, double u_ff, double dt) {
        ServoState s{lag_state, last_velocity.has_value(), last_velocity.value_or(0.0)};
        const ServoOut o = servo_step(spec, s, position_ref, position, velocity, u_ff, dt);
        return std::make_tuple(s.lag_state, o.voltage, o.error, o.brake_active, o.saturated);
      },
      nb::arg("spec"), nb::arg("lag_state"), nb::arg("last_velocity").none(), nb::arg("position_ref"),
      nb::arg("position"), nb::arg("velocity"), nb::arg("u_ff"), nb::arg("dt"),
      "ServoLaw.step: (lag_state, voltage, error, brake_active, saturated)");
  m.def("feedforward_voltage", &feedforward_voltage, nb::arg("spec"), nb::arg("tau_ff"), nb::arg("velocity_ref"),
        nb::arg("add_velocity_term"));

  nb::class_<JointServoCore>(m, "JointServoCore")
      .def(nb::init<const ServoSpec &, double, bool>(), nb::arg("spec"), nb::arg("dt"), nb::arg("require_feedforward"))
      .def(
          "set_reference",
          [](JointServoCore &s, long long start_tick, const Column &position, const Column &velocity,
             long long last_tick, long long reference_id) {
            s.set_reference(start_tick, copy_of(position), copy_of(velocity), last_tick, reference_id);
          },
          nb::arg("start_tick"), nb::arg("position"), nb::arg("velocity"), nb::arg("last_tick"),
          nb::arg("reference_id"))
      .def(
          "set_feedforward",
          [](JointServoCore &s, long long reference_id, long long start_tick, long long end_tick,
             const Column &torque, bool add_velocity_term) {
            s.set_feedforward(reference_id, start_tick, end_tick, copy_of(torque), add_velocity_term);
          },
          nb::arg("reference_id"), nb::arg("start_tick"), nb::arg("end_tick"), nb::arg("torque"),
          nb::arg("add_velocity_term"))
      .def(
          "answer",
          [](JointServoCore &s, long long tick, double position, double velocity) -> Answered {
            const Answer a = s.answer(tick, position, velocity);
            if (a != Answer::COMMAND) return static_cast<int>(a);
            return command_tuple(s.answered());
          },
          nb::arg("tick"), nb::arg("position"), nb::arg("velocity"),
          "JointServo.answer: the command's fields, or the code of why not (1 repeat, 2 stale, 3 and 4 waiting)")
      .def_prop_ro("answered",
                   [](const JointServoCore &s) -> std::optional<CommandTuple> {
                     if (!s.has_answer()) return std::nullopt;
                     return command_tuple(s.answered());
                   })
      .def_rw("feedforward_gone", &JointServoCore::feedforward_gone)
      .def_prop_ro("has_feedforward", &JointServoCore::has_feedforward)
      .def_prop_ro("lag_state", [](const JointServoCore &s) { return s.state().lag_state; })
      .def_prop_ro("last_velocity", [](const JointServoCore &s) -> std::optional<double> {
        if (!s.state().has_last_velocity) return std::nullopt;
        return s.state().last_velocity;
      });

  nb::class_<CommandLayout>(m, "CommandLayout")
      .def(
          "__init__",
          [](CommandLayout *l, nb::bytes bytes, size_t stamp, size_t tick, size_t numbers, size_t brake,
             size_t reference_id) {
            new (l) CommandLayout{std::string(bytes.c_str(), bytes.size()), stamp, tick, numbers, brake, reference_id};
          },
          nb::arg("template"), nb::arg("stamp"), nb::arg("tick"), nb::arg("numbers"), nb::arg("brake"),
          nb::arg("reference_id"));

  nb::class_<ComposedServos>(m, "ComposedServos")
      .def(nb::init<std::vector<nb::object>, std::vector<long>, std::vector<CommandLayout>>(), nb::arg("servos"),
           nb::arg("columns"), nb::arg("layouts"))
      .def("answer", &ComposedServos::answer, nb::arg("tick"), nb::arg("sec"), nb::arg("nanosec"),
           nb::arg("position"), nb::arg("velocity"),
           "each servo's code, command bytes, NOT_FINITE (-1) or error message for this state");

  nb::class_<ServoBank>(m, "ServoBank")
      .def(nb::init<std::vector<ServoSpec>, std::vector<int>>(), nb::arg("specs"), nb::arg("joints"));

  m.def("floor_rk4", &floor_rk4, nb::arg("model_archive"), nb::arg("q0"), nb::arg("ticks"), nb::arg("dt"),
        nb::arg("kp"), nb::arg("kd"), "The bench's compiled RK4 floor: wall seconds of ``ticks`` bare ticks");
  m.def("run_ticks", &run_ticks, nb::arg("plant"), nb::arg("bank"), nb::arg("count"), nb::arg("period"),
        nb::arg("ref_position"), nb::arg("ref_velocity"), nb::arg("ff_torque"), nb::arg("add_velocity_term"),
        nb::arg("torque_noise").none(), nb::arg("position_noise").none(), nb::arg("velocity_noise").none(),
        nb::arg("tape"), nb::arg("final_row") = false,
        "simulate's loop over count ticks (the last one not stepped when final_row)");
}
