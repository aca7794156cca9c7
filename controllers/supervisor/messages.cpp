#include "controllers/supervisor/messages.h"

#include <algorithm>

namespace torquelab::supervisor {

bool state_fits(const joint_state_t& m, int num_joints) {
  return m.num_joints == num_joints && static_cast<int>(m.position.size()) == num_joints &&
         static_cast<int>(m.velocity.size()) == num_joints;
}

JointStateView state_view(const joint_state_t& m, bool seed_from_applied) {
  const int n = m.num_joints;
  const bool torques =
      static_cast<int>(m.torque_applied.size()) == n && static_cast<int>(m.torque_measured.size()) == n;
  return {m.utime,
          m.seq,
          n,
          m.position.data(),
          m.velocity.data(),
          torques ? m.torque_measured.data() : nullptr,
          torques && seed_from_applied ? m.torque_applied.data() : nullptr};
}

WrenchReading wrench_reading(const wrench_t& m) {
  WrenchReading r;
  for (int i = 0; i < 3; ++i) r.wrench[i] = m.force[i], r.wrench[3 + i] = m.torque[i];
  r.status = static_cast<WrenchReading::Status>(m.status);
  r.seq = m.seq;
  return r;
}

bool to_setpoint(const setpoint_t& m, Setpoint& out, std::string& why) {
  if (m.kind < setpoint_t::JOINT || m.kind > setpoint_t::POSTURE) {
    why = "unknown set-point kind " + std::to_string(m.kind);
    return false;
  }
  // The value count is checked in one place, Supervisor::set_goal (for this path and for a
  // caller of the core): out carries the count as sent, and at most kMaxValues of the values.
  const int count = static_cast<int>(m.values.size());
  out = Setpoint{};
  out.kind = static_cast<Setpoint::Kind>(m.kind);
  out.duration = m.duration;
  out.num_values = count;
  out.force_mask = static_cast<uint8_t>(m.force_mask);
  for (int i = 0; i < std::min(count, Setpoint::kMaxValues); ++i) out.values[i] = m.values[i];
  return true;
}

}  // namespace torquelab::supervisor
