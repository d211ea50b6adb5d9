// One joint's servo over ticks, compiled: what a servo node answers a state with.
//
// The readable formulation, and the oracle of this code's tests, is
// ddarm_control/ddarm_control/joint_servo.py (JointServo): the latest window of the
// reference and of the feedforward torques computed for it, a tick answered once (asked
// again, the same answer without advancing the law's state), an earlier tick stale, a tick
// no window reaches yet waiting. The law is servo_tick.hpp's, so an answer has the Python
// servo's bits.
#pragma once

#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "servo_tick.hpp"

namespace ddarm_core {

// joint_servo.py's Waiting and a repeated answer, as answer()'s codes
enum class Answer { COMMAND = 0, REPEAT = 1, STALE_STATE = 2, WAITING_REFERENCE = 3, WAITING_FEEDFORWARD = 4 };

// joint_servo.py's Command (repeat: Answer::REPEAT)
struct JointCommand {
  long long tick = 0;
  double voltage = 0, feedforward = 0, error = 0;
  bool brake_active = false, saturated = false;
  double reference_position = 0, lag_state = 0;
  long long reference_id = 0;
};

// window_row's None: a tick only a later window reaches
constexpr long NO_ROW = std::numeric_limits<long>::min();

// reference.py's window_row: the row of ``tick`` in samples start .. start + n - 1 of a
// reference whose last sample is at ``end`` (of an empty window, 0 or -1 as there: no
// sample, which answer() refuses as the Python's indexing does)
inline long window_row(long long start, long long n, long long end, long long tick) {
  const long long row = tick - start;
  if (row < 0) return 0;
  if (row < n) return static_cast<long>(row);
  return start + n - 1 >= end ? static_cast<long>(n - 1) : NO_ROW;
}

class JointServoCore {
 public:
  JointServoCore(const ServoSpec &spec, double dt, bool require_feedforward)
      : spec_(spec), dt_(dt), require_feedforward_(require_feedforward) {}

  // this joint's columns of a reference window (JointServo.set_reference)
  void set_reference(long long start_tick, std::vector<double> position, std::vector<double> velocity,
                     long long last_tick, long long reference_id) {
    if (position.size() != velocity.size()) throw std::invalid_argument("a reference's columns differ in length");
    ref_start_ = start_tick;
    ref_last_ = last_tick;
    ref_id_ = reference_id;
    ref_position_ = std::move(position);
    ref_velocity_ = std::move(velocity);
    has_reference_ = true;
  }

  // tau_r at ticks start_tick .. of reference ``reference_id``, which ends at end_tick
  void set_feedforward(long long reference_id, long long start_tick, long long end_tick, std::vector<double> torque,
                       bool add_velocity_term) {
    ff_id_ = reference_id;
    ff_start_ = start_tick;
    ff_end_ = end_tick;
    ff_torque_ = std::move(torque);
    ff_add_velocity_term_ = add_velocity_term;
    has_feedforward_ = true;
  }

  Answer answer(long long tick, double position, double velocity) {
    if (has_answer_) {
      if (tick == answered_.tick) return Answer::REPEAT;
      if (tick < answered_.tick) return Answer::STALE_STATE;
    }
    if (!has_reference_) return Answer::WAITING_REFERENCE;
    const long long n = static_cast<long long>(ref_position_.size());
    const long row = window_row(ref_start_, n, ref_last_, tick);
    if (row == NO_ROW) return Answer::WAITING_REFERENCE;
    long ff_row = NO_ROW;
    if (has_feedforward_ && ff_id_ == ref_id_)
      ff_row = window_row(ff_start_, static_cast<long long>(ff_torque_.size()), ff_end_, tick);
    const bool has_ff_row = ff_row != NO_ROW;
    if (require_feedforward_ && !has_ff_row && !feedforward_gone) return Answer::WAITING_FEEDFORWARD;
    // an empty window is refused where the Python indexes it: after the waits
    if (n == 0) throw std::out_of_range("the reference window is empty");
    if (has_ff_row && ff_torque_.empty()) throw std::out_of_range("the feedforward window is empty");
    const double position_ref = ref_position_[row];
    const double tau_ff = has_ff_row ? ff_torque_[ff_row] : 0.0;
    const bool add_velocity_term = has_ff_row ? ff_add_velocity_term_ : false;
    const double u_ff = feedforward_voltage(spec_, tau_ff, ref_velocity_[row], add_velocity_term);
    const ServoOut o = servo_step(spec_, state_, position_ref, position, velocity, u_ff, dt_);
    answered_ = JointCommand{tick,         o.voltage, u_ff, o.error, o.brake_active, o.saturated, position_ref,
                             state_.lag_state, ref_id_};
    has_answer_ = true;
    return Answer::COMMAND;
  }

  const JointCommand &answered() const { return answered_; }
  bool has_answer() const { return has_answer_; }
  const ServoState &state() const { return state_; }
  bool has_feedforward() const { return has_feedforward_; }

  bool feedforward_gone = false;  // the feedforward node is known to be gone: feedback alone

 private:
  ServoSpec spec_;
  double dt_;
  bool require_feedforward_;
  ServoState state_;
  bool has_reference_ = false;
  long long ref_start_ = 0, ref_last_ = 0, ref_id_ = 0;
  std::vector<double> ref_position_, ref_velocity_;
  bool has_feedforward_ = false;
  long long ff_id_ = 0, ff_start_ = 0, ff_end_ = 0;
  std::vector<double> ff_torque_;
  bool ff_add_velocity_term_ = false;
  bool has_answer_ = false;
  JointCommand answered_;
};

// Where a joint's ddarm_msgs/JointCommand CDR bytes hold each field: messages/cdr.py's
// JointCommandCdr computes them from the message definition (``layout``), and its template
// holds the rest (the encapsulation, the frame id and the joint's name). The types are the
// message's: stamp int32 sec and uint32 nanosec, uint64 tick, float64 voltage, feedforward
// and error (consecutive), a bool's byte, uint32 reference_id; little-endian (CDR_LE).
struct CommandLayout {
  std::string bytes;  // the template
  size_t stamp = 0, tick = 0, numbers = 0, brake = 0, reference_id = 0;
};

template <typename T>
void put_at(std::string &buf, size_t offset, T value) {
  if (offset + sizeof(T) > buf.size()) throw std::out_of_range("a command's field beyond its template");
  std::memcpy(&buf[offset], &value, sizeof(T));
}

// The command's bytes, stamped sec.nanosec: JointCommandCdr.encode's bytes of the same numbers
inline std::string command_bytes(const CommandLayout &l, int32_t sec, uint32_t nanosec, const JointCommand &c) {
  std::string buf = l.bytes;
  put_at<int32_t>(buf, l.stamp, sec);
  put_at<uint32_t>(buf, l.stamp + 4, nanosec);
  put_at<uint64_t>(buf, l.tick, static_cast<uint64_t>(c.tick));
  put_at<double>(buf, l.numbers, c.voltage);
  put_at<double>(buf, l.numbers + 8, c.feedforward);
  put_at<double>(buf, l.numbers + 16, c.error);
  put_at<uint8_t>(buf, l.brake, c.brake_active ? 1 : 0);
  put_at<uint32_t>(buf, l.reference_id, static_cast<uint32_t>(c.reference_id));
  return buf;
}

inline bool little_endian_host() {
  const uint16_t one = 1;
  unsigned char first = 0;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

}  // namespace ddarm_core
