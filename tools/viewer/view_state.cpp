#include "view_state.h"

#include <cmath>

#include "lcmtypes/channels.h"

namespace torquelab::viewer {
namespace {

using nlohmann::json;

template <typename T>
std::optional<T> decode_counted(ViewState& s, const std::string& channel, const void* data, int64_t size,
                                const char* type) {
  ++s.received[channel];
  auto m = channels::decode<T>(data, size);
  if (!m) {
    ++s.malformed[channel];
    s.last_error = channel + ": " + std::to_string(size) + " bytes that do not decode as torquelab." + type +
                   " (wrong type, truncated or corrupt); dropped";
  }
  return m;
}

json vec(const double* v, int n) { return json(std::vector<double>(v, v + n)); }

double age_s(int64_t now_us, int64_t at_us) { return at_us ? (now_us - at_us) * 1e-6 : -1.0; }

}  // namespace

std::string hal_state_name(int state) {
  switch (state) {
    case hal_status_t::STATE_DISABLED: return "disabled";
    case hal_status_t::STATE_ENABLED: return "enabled";
    case hal_status_t::STATE_HOLD: return "hold";
    case hal_status_t::STATE_FAULT: return "fault";
    case hal_status_t::STATE_ESTOP: return "estop";
    default: return "state " + std::to_string(state);
  }
}

void rpy_to_quat(double roll, double pitch, double yaw, double q[4]) {
  const double cr = std::cos(roll / 2), sr = std::sin(roll / 2);
  const double cp = std::cos(pitch / 2), sp = std::sin(pitch / 2);
  const double cy = std::cos(yaw / 2), sy = std::sin(yaw / 2);
  q[0] = cr * cp * cy + sr * sp * sy;
  q[1] = sr * cp * cy - cr * sp * sy;
  q[2] = cr * sp * cy + sr * cp * sy;
  q[3] = cr * cp * sy - sr * sp * cy;
}

bool fold(ViewState& s, const std::string& channel, const void* data, int64_t size, int64_t now_us) {
  const std::string& p = s.prefix;
  if (channel == channels::joint_state(p)) {
    if (auto m = decode_counted<joint_state_t>(s, channel, data, size, "joint_state_t")) {
      s.joint_state = std::move(*m);
      s.joint_state_at_us = now_us;
    }
  } else if (channel == channels::ft(p)) {
    if (auto m = decode_counted<wrench_t>(s, channel, data, size, "wrench_t")) {
      s.wrench = std::move(*m);
      s.wrench_at_us = now_us;
    }
  } else if (channel == channels::hal_status(p)) {
    if (auto m = decode_counted<hal_status_t>(s, channel, data, size, "hal_status_t")) {
      if (s.hal && s.hal->instance != m->instance) ++s.hal_restarts;
      s.hal = std::move(*m);
      s.hal_at_us = now_us;
    }
  } else if (channel == channels::supervisor_status(p)) {
    if (auto m = decode_counted<supervisor_status_t>(s, channel, data, size, "supervisor_status_t")) {
      if (!m->fallback_reason.empty()) {
        s.last_fallback = m->fallback_reason;
        s.last_fallback_at_us = now_us;
      }
      // The goal ends when the supervisor refuses it or the arm is handed to a joint-space law.
      if (s.goal && m->request_id == s.goal->request_id && !m->request_ok) s.goal.reset();
      if (s.goal && (m->active == "hold" || m->active == "joint_pd") && m->blending_to.empty()) s.goal.reset();
      s.supervisor = std::move(*m);
      s.supervisor_at_us = now_us;
    }
  } else if (channel == channels::setpoint(p)) {
    if (auto m = decode_counted<setpoint_t>(s, channel, data, size, "setpoint_t")) {
      if (m->kind == setpoint_t::POSE && m->num_values == 7) {
        PoseGoal g;
        g.request_id = m->request_id;
        for (int i = 0; i < 3; ++i) g.xyz[i] = m->values[i];
        const double n = std::sqrt(m->values[3] * m->values[3] + m->values[4] * m->values[4] +
                                   m->values[5] * m->values[5] + m->values[6] * m->values[6]);
        for (int i = 0; i < 4; ++i) g.quat_wxyz[i] = n > 0 ? m->values[3 + i] / n : (i == 0);
        s.goal = g;
      } else if (m->kind == setpoint_t::POSE_RPY && m->num_values == 6) {
        PoseGoal g;
        g.request_id = m->request_id;
        for (int i = 0; i < 3; ++i) g.xyz[i] = m->values[i];
        rpy_to_quat(m->values[3], m->values[4], m->values[5], g.quat_wxyz);
        s.goal = g;
      } else if (m->kind == setpoint_t::JOINT || m->kind == setpoint_t::POSTURE) {
        if (m->kind == setpoint_t::JOINT) s.goal.reset();
      }
    }
  } else {
    return false;
  }
  return true;
}

json to_frame(const ViewState& s, int64_t now_us, int64_t stale_after_us) {
  json f;
  f["type"] = "frame";
  f["prefix"] = s.prefix;
  const bool no_state = !s.joint_state || now_us - s.joint_state_at_us > stale_after_us;
  f["no_state"] = no_state;
  f["state_age_s"] = age_s(now_us, s.joint_state_at_us);
  if (s.joint_state) {
    const auto& j = *s.joint_state;
    const int n = std::min<int>(j.num_joints, static_cast<int>(j.position.size()));
    f["joint_state"] = {{"seq", j.seq},
                        {"utime", j.utime},
                        {"position", vec(j.position.data(), n)},
                        {"velocity", vec(j.velocity.data(), std::min<int>(n, j.velocity.size()))},
                        {"torque_applied", vec(j.torque_applied.data(), std::min<int>(n, j.torque_applied.size()))}};
  } else {
    f["joint_state"] = nullptr;
  }
  if (s.wrench) {
    const auto& w = *s.wrench;
    f["wrench"] = {{"seq", w.seq},
                   {"frame", w.frame},
                   {"force", vec(w.force, 3)},
                   {"torque", vec(w.torque, 3)},
                   {"status", w.status},
                   {"age_s", age_s(now_us, s.wrench_at_us)}};
  } else {
    f["wrench"] = nullptr;
  }
  if (s.hal) {
    const auto& h = *s.hal;
    f["hal"] = {{"robot", h.robot},
                {"backend", h.backend},
                {"state", hal_state_name(h.state)},
                {"reason", h.state_reason},
                {"cycles", h.cycles},
                {"overruns", h.overruns},
                {"watchdog_trips", h.watchdog_trips},
                {"period_p99_us", h.period_p99_us},
                {"jitter_p99_us", h.jitter_p99_us},
                {"cmd_latency_p50_us", h.cmd_latency_p50_us},
                {"cmd_latency_p99_us", h.cmd_latency_p99_us},
                {"last_error", h.last_error},
                {"paused", h.paused},
                {"restarts", s.hal_restarts},
                {"age_s", age_s(now_us, s.hal_at_us)}};
  } else {
    f["hal"] = nullptr;
  }
  if (s.supervisor) {
    const auto& u = *s.supervisor;
    f["supervisor"] = {{"active", u.active},
                       {"blending_to", u.blending_to},
                       {"blend_progress", u.blend_progress},
                       {"fallback_reason", u.fallback_reason},
                       {"fallbacks", u.fallbacks},
                       {"commanding", u.commanding},
                       {"state_stale", u.state_stale},
                       {"cycles", u.cycles},
                       {"overruns", u.overruns},
                       {"compute_p50_us", u.compute_p50_us},
                       {"compute_p99_us", u.compute_p99_us},
                       {"latency_p50_us", u.latency_p50_us},
                       {"latency_p99_us", u.latency_p99_us},
                       {"request_message", u.request_message},
                       {"age_s", age_s(now_us, s.supervisor_at_us)}};
  } else {
    f["supervisor"] = nullptr;
  }
  f["last_fallback"] = s.last_fallback.empty()
                           ? json(nullptr)
                           : json{{"reason", s.last_fallback}, {"age_s", age_s(now_us, s.last_fallback_at_us)}};
  if (s.goal) {
    f["goal"] = {{"xyz", vec(s.goal->xyz, 3)}, {"quat_wxyz", vec(s.goal->quat_wxyz, 4)}};
  } else {
    f["goal"] = nullptr;
  }
  int64_t bad = 0;
  for (const auto& [ch, n] : s.malformed) bad += n;
  f["input"] = {
      {"received", s.received}, {"malformed", s.malformed}, {"malformed_total", bad}, {"last_error", s.last_error}};
  return f;
}

}  // namespace torquelab::viewer
