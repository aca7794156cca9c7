#include "torquelab/export_tables.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <ctime>
#include <limits>
#include <optional>
#include <set>

#include "lcmtypes/channels.h"
#include "torquelab/hal_request_t.hpp"
#include "torquelab/hal_status_t.hpp"
#include "torquelab/names.h"
#include "torquelab/joint_command_t.hpp"
#include "torquelab/joint_state_t.hpp"
#include "torquelab/setpoint_t.hpp"
#include "torquelab/supervisor_request_t.hpp"
#include "torquelab/supervisor_status_t.hpp"
#include "torquelab/wrench_t.hpp"

namespace torquelab::cli {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kUs = 1e-6;  // µs → s

/// Appends one row: on a table's first row it creates the columns in call order, on later rows
/// it fills them in the same order (the same calls, so the same names).
class Row {
 public:
  explicit Row(Table& t) : t_(t), first_(t.rows == 0) {}
  ~Row() { ++t_.rows; }
  void real(const std::string& name, double v, const char* unit, const char* what = "") {
    column(name, Column::Kind::Real, unit, what).real.push_back(v);
  }
  void integer(const std::string& name, int64_t v, const char* unit = "", const char* what = "") {
    column(name, Column::Kind::Integer, unit, what).integer.push_back(v);
  }
  void text(const std::string& name, const std::string& v, const char* what = "") {
    column(name, Column::Kind::Text, "", what).text.push_back(v);
  }

 private:
  Column& column(const std::string& name, Column::Kind kind, const char* unit, const char* what) {
    if (first_) {
      Column c;
      c.name = name;
      c.kind = kind;
      c.unit = unit;
      c.description = what;
      t_.columns.push_back(std::move(c));
      return t_.columns.back();
    }
    Column& c = t_.columns.at(next_++);
    if (c.name != name || c.kind != kind) {  // a programmer error: the rows of a table differ
      std::fprintf(stderr, "torquelab export: %s: column %zu is %s, a row gave %s\n", t_.channel.c_str(), next_ - 1,
                   c.name.c_str(), name.c_str());
      std::abort();
    }
    return c;
  }
  Table& t_;
  bool first_;
  size_t next_ = 0;
};

std::string j(const char* stem, int i) { return stem + std::to_string(i + 1); }

const char* ft_status_name(int s) {
  switch (s) {
    case wrench_t::STATUS_OK: return "ok";
    case wrench_t::STATUS_SATURATED: return "saturated";
    case wrench_t::STATUS_FAULT: return "fault";
    case wrench_t::STATUS_ABSENT: return "absent";
  }
  return "unknown";
}
const char* setpoint_kind_name(int k) {
  switch (k) {
    case setpoint_t::JOINT: return "joint";
    case setpoint_t::POSE: return "pose";
    case setpoint_t::POSE_RPY: return "pose_rpy";
    case setpoint_t::WRENCH: return "wrench";
    case setpoint_t::POSTURE: return "posture";
  }
  return "unknown";
}
const char* supervisor_request_name(int k) {
  static const char* names[] = {"",          "load",   "unload",  "reload", "switch",
                                "set_param", "enable", "disable", "estop",  "reset"};
  return k >= 1 && k <= 9 ? names[k] : "unknown";
}
const char* hal_request_name(int k) {
  static const char* names[] = {"",      "enable", "disable", "acquire", "release",
                                "reset", "estop",  "tare",    "hold",    "run_to"};
  return k >= 1 && k <= 9 ? names[k] : "unknown";
}

/// The channel kinds, in table order: the suffix after <P>_ and the LCM type.
struct Kind {
  const char* suffix;
  const char* type;
};
const Kind kKinds[] = {{"_JOINT_STATE", "torquelab.joint_state_t"},
                       {"_FT", "torquelab.wrench_t"},
                       {"_JOINT_COMMAND", "torquelab.joint_command_t"},
                       {"_SETPOINT", "torquelab.setpoint_t"},
                       {"_SUPERVISOR_STATUS", "torquelab.supervisor_status_t"},
                       {"_HAL_STATUS", "torquelab.hal_status_t"},
                       {"_SUPERVISOR_REQUEST", "torquelab.supervisor_request_t"},
                       {"_HAL_REQUEST", "torquelab.hal_request_t"}};

/// The LCM fingerprint of kind k's type (the first 8 bytes of every message of it).
int64_t type_hash(int k) {
  switch (k) {
    case 0: return joint_state_t::getHash();
    case 1: return wrench_t::getHash();
    case 2: return joint_command_t::getHash();
    case 3: return setpoint_t::getHash();
    case 4: return supervisor_status_t::getHash();
    case 5: return hal_status_t::getHash();
    case 6: return supervisor_request_t::getHash();
    case 7: return hal_request_t::getHash();
  }
  return 0;
}

/// The kind index of `channel`, or -1. The longest matching suffix wins (X_HAL_STATUS is not X_FT).
int kind_of(const std::string& channel) {
  int best = -1;
  size_t best_len = 0;
  for (int k = 0; k < static_cast<int>(std::size(kKinds)); ++k) {
    const std::string s = kKinds[k].suffix;
    if (channel.size() > s.size() && channel.compare(channel.size() - s.size(), s.size(), s) == 0 &&
        s.size() > best_len)
      best = k, best_len = s.size();
  }
  return best;
}

std::string iso_utc(int64_t utime) {
  const std::time_t s = static_cast<std::time_t>(utime / 1000000);
  std::tm tm{};
  gmtime_r(&s, &tm);
  char b[40];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%S", &tm);
  char out[48];
  std::snprintf(out, sizeof out, "%s.%03dZ", b, static_cast<int>((utime / 1000) % 1000));
  return out;
}

std::string not_recorded(const std::string& why) { return "not recorded (" + why + ")"; }

}  // namespace

Export build_export(const LcmLog& log, const nlohmann::json& run_info) {
  // Pass 1: the joint count (first joint state, else the first HAL status), the set-points' widest
  // value vector, and the HAL time of every joint state (commands answer one by seq).
  int n = -1;
  int max_values = 0;
  std::optional<int64_t> t0_utime;
  std::map<std::string, std::map<int64_t, int64_t>> utime_of_seq;  // per prefix
  for (const LogEvent& ev : log.events) {
    const int k = kind_of(ev.channel);
    if (k == 0) {
      if (auto m = channels::decode<joint_state_t>(ev.data.data(), ev.data.size())) {
        if (n < 0) n = m->num_joints;
        if (!t0_utime) t0_utime = m->utime;
        const std::string prefix = ev.channel.substr(0, ev.channel.size() - std::string(kKinds[0].suffix).size());
        utime_of_seq[prefix][m->seq] = m->utime;
      }
    } else if (k == 3) {
      if (auto m = channels::decode<setpoint_t>(ev.data.data(), ev.data.size()))
        max_values = std::max(max_values, static_cast<int>(m->num_values));
    }
  }
  if (n < 0)
    for (const LogEvent& ev : log.events)
      if (kind_of(ev.channel) == 5)
        if (auto m = channels::decode<hal_status_t>(ev.data.data(), ev.data.size())) {
          n = m->num_joints;
          break;
        }
  const auto hal_t = [&](int64_t utime) { return t0_utime ? (utime - *t0_utime) * kUs : kNaN; };

  Export out;
  std::map<std::string, size_t> table_of;  // channel → index in out.tables
  std::map<std::string, int64_t> unknown;  // channel → events not of a torquelab channel
  std::map<std::string, std::string> hal_who, sup_who;
  std::string robot, backend, ft_frame;
  std::set<std::string> robots, backends, ft_frames;
  nlohmann::ordered_json plugins = nlohmann::ordered_json::object();
  double now = kNaN;  // HAL time of the last joint state logged
  double last_state_t = 0;
  const int64_t log0 = log.events.empty() ? 0 : log.events.front().timestamp_us;

  // Tables in kind order, then channel name: create them all first.
  std::vector<std::pair<int, std::string>> order;
  for (const LogEvent& ev : log.events) {
    const int k = kind_of(ev.channel);
    if (k < 0) {
      if (ev.channel != "LCM_SELF_TEST") ++unknown[ev.channel];  // LCM's own start-up probe: no data
      continue;
    }
    if (!table_of.count(ev.channel)) {
      table_of[ev.channel] = 0;
      order.push_back({k, ev.channel});
    }
  }
  std::sort(order.begin(), order.end());
  for (const auto& [k, channel] : order) {
    table_of[channel] = out.tables.size();
    Table t;
    t.channel = channel;
    t.type = kKinds[k].type;
    out.tables.push_back(std::move(t));
  }
  if (out.tables.empty())
    throw LcmLogError("'" + log.path + "' holds " + std::to_string(log.events.size()) +
                      " events but none on a torquelab channel (expected <PREFIX>_JOINT_STATE, _FT, _JOINT_COMMAND, "
                      "_SETPOINT, _SUPERVISOR_STATUS, _HAL_STATUS, _SUPERVISOR_REQUEST or _HAL_REQUEST)");

  auto mismatch = [&](Table& t, int count) {
    ++t.skipped;
    t.note = "rows with " + std::to_string(count) + " joints skipped: the recording's joint count is " +
             std::to_string(n) + " (its first joint state)";
  };

  for (const LogEvent& ev : log.events) {
    const int k = kind_of(ev.channel);
    if (k < 0) continue;
    Table& t = out.tables[table_of[ev.channel]];
    const void* d = ev.data.data();
    const int64_t size = static_cast<int64_t>(ev.data.size());
    const double log_time = (ev.timestamp_us - log0) * kUs;
    switch (k) {
      case 0: {
        auto m = channels::decode<joint_state_t>(d, size);
        if (!m) break;
        if (m->num_joints != n) {
          mismatch(t, m->num_joints);
          continue;
        }
        now = hal_t(m->utime);
        last_state_t = now;
        Row r(t);
        r.real("t", now, "s", "HAL time since the recording's first joint state");
        r.real("log_time", log_time, "s", "lcm-logger receive time since the recording's first event");
        r.integer("utime", m->utime, "µs", "HAL clock (sim: simulated time since start)");
        r.integer("seq", m->seq, "", "cycle counter; commands answer it");
        for (int i = 0; i < n; ++i) r.real(j("q", i), m->position[i], "rad", "joint angle (URDF zero and axis sign)");
        for (int i = 0; i < n; ++i) r.real(j("qd", i), m->velocity[i], "rad/s", "joint rate");
        for (int i = 0; i < n; ++i)
          r.real(j("tau_measured", i), m->torque_measured[i], "N·m", "joint torque sensed by the drive");
        for (int i = 0; i < n; ++i)
          r.real(j("tau_applied", i), m->torque_applied[i], "N·m", "torque the HAL applied after its limits");
        r.integer("hal_state", m->hal_state, "", "hal_status_t.STATE_* at this cycle");
        r.text("hal_state_name", hal_state_name(m->hal_state, "unknown"));
        continue;
      }
      case 1: {
        auto m = channels::decode<wrench_t>(d, size);
        if (!m) break;
        ft_frames.insert(m->frame);
        Row r(t);
        r.real("t", hal_t(m->utime), "s", "HAL time since the recording's first joint state");
        r.real("log_time", log_time, "s", "lcm-logger receive time since the recording's first event");
        r.integer("utime", m->utime, "µs", "HAL clock, the same cycle as the joint state");
        r.integer("seq", m->seq, "", "joint_state_t.seq of the same cycle");
        static const char* f[] = {"fx", "fy", "fz"};
        static const char* tq[] = {"tx", "ty", "tz"};
        for (int i = 0; i < 3; ++i) r.real(f[i], m->force[i], "N", "force the tool exerts on the flange, sensor frame");
        for (int i = 0; i < 3; ++i) r.real(tq[i], m->torque[i], "N·m", "torque about the sensor frame origin");
        r.integer("status", m->status, "", "wrench_t.STATUS_*");
        r.text("status_name", ft_status_name(m->status));
        continue;
      }
      case 2: {
        auto m = channels::decode<joint_command_t>(d, size);
        if (!m) break;
        if (m->num_joints != n) {
          mismatch(t, m->num_joints);
          continue;
        }
        const std::string prefix = ev.channel.substr(0, ev.channel.size() - std::string(kKinds[2].suffix).size());
        const auto& seqs = utime_of_seq[prefix];
        const auto it = seqs.find(m->state_seq);
        Row r(t);
        r.real("t", it == seqs.end() ? kNaN : hal_t(it->second), "s",
               "HAL time of the joint state it answers (state_seq); NaN if not recorded");
        r.real("log_time", log_time, "s", "lcm-logger receive time since the recording's first event");
        r.integer("utime", m->utime, "µs", "sender's wall clock when sent");
        r.integer("state_seq", m->state_seq, "", "joint_state_t.seq it was computed from");
        r.integer("lease", m->lease, "", "HAL lease id");
        for (int i = 0; i < n; ++i) r.real(j("tau_cmd", i), m->torque[i], "N·m", "commanded joint torque");
        continue;
      }
      case 3: {
        auto m = channels::decode<setpoint_t>(d, size);
        if (!m) break;
        Row r(t);
        r.real("t", now, "s", "HAL time of the last joint state logged before it");
        r.real("log_time", log_time, "s", "lcm-logger receive time since the recording's first event");
        r.integer("utime", m->utime, "µs", "sender's wall clock");
        r.integer("request_id", m->request_id);
        r.integer("kind", m->kind, "", "setpoint_t kind constant");
        r.text("kind_name", setpoint_kind_name(m->kind));
        r.real("duration", m->duration, "s", "interpolation time; 0 = streamed");
        r.integer("num_values", m->num_values);
        for (int i = 0; i < max_values; ++i)
          r.real(j("value", i), i < m->num_values ? m->values[i] : kNaN, "by kind",
                 "joint/posture: rad; pose: x y z m, qw qx qy qz; pose_rpy: x y z m, roll pitch yaw rad; "
                 "wrench: fx fy fz N, tx ty tz N·m (task frame)");
        r.integer("force_mask", m->force_mask, "", "wrench: bit i = task axis i force-controlled");
        continue;
      }
      case 4: {
        auto m = channels::decode<supervisor_status_t>(d, size);
        if (!m) break;
        robots.insert(m->robot);
        sup_who[std::to_string(m->instance)] = "host " + m->host + ", pid " + std::to_string(m->pid);
        for (const plugin_info_t& p : m->plugins) {
          auto& e = plugins[p.name];
          e["version"] = p.version;
          e["path"] = p.path;
          e["needs"] = p.needs;
          e["load_generation"] = std::max<int64_t>(e.value("load_generation", 0), p.load_generation);
          if (!p.unavailable.empty()) e["unavailable"] = p.unavailable;
        }
        Row r(t);
        r.real("t", now, "s", "HAL time of the last joint state logged before it");
        r.real("log_time", log_time, "s", "lcm-logger receive time since the recording's first event");
        r.integer("utime", m->utime, "µs", "supervisor wall clock");
        r.integer("instance", m->instance, "", "the supervisor's random id");
        r.integer("commanding", m->commanding, "", "1 while it commands under a lease");
        r.integer("lease", m->lease);
        r.text("active", m->active, "active controller (hold = built-in fallback)");
        r.text("blending_to", m->blending_to, "controller being cross-faded in");
        r.real("blend_progress", m->blend_progress, "1", "0..1 of the cross-fade");
        r.text("fallback_reason", m->fallback_reason, "why hold took over");
        r.integer("state_stale", m->state_stale);
        r.integer("num_plugins", m->num_plugins);
        r.integer("cycles", m->cycles);
        r.integer("overruns", m->overruns);
        r.real("compute_p50", m->compute_p50_us * kUs, "s", "per-cycle compute time, last interval");
        r.real("compute_p99", m->compute_p99_us * kUs, "s");
        r.real("compute_max", m->compute_max_us * kUs, "s");
        r.real("max_torque_step", m->max_torque_step, "N·m", "largest per-cycle |Δτ| over the last interval");
        r.real("latency_p50", m->latency_p50_us * kUs, "s", "state received → command published");
        r.real("latency_p99", m->latency_p99_us * kUs, "s");
        r.real("latency_max", m->latency_max_us * kUs, "s");
        r.integer("fallbacks", m->fallbacks);
        r.integer("rate_limited_cycles", m->rate_limited_cycles);
        r.integer("commands_published", m->commands_published);
        r.integer("malformed_messages", m->malformed_messages);
        r.text("last_error", m->last_error);
        r.integer("request_id", m->request_id);
        r.integer("request_ok", m->request_ok);
        r.text("request_message", m->request_message);
        r.real("request_time", m->request_utime < 0 ? kNaN : hal_t(m->request_utime), "s",
               "HAL time of the cycle the request took effect in; NaN if not via a cycle");
        r.integer("other_owner_heard", m->other_owner_heard);
        r.text("other_owner", m->other_owner);
        continue;
      }
      case 5: {
        auto m = channels::decode<hal_status_t>(d, size);
        if (!m) break;
        if (m->num_joints != n) {
          mismatch(t, m->num_joints);
          continue;
        }
        robots.insert(m->robot);
        backends.insert(m->backend);
        hal_who[std::to_string(m->instance)] =
            "robot '" + m->robot + "', backend " + m->backend + ", host " + m->host + ", pid " + std::to_string(m->pid);
        Row r(t);
        r.real("t", now, "s", "HAL time of the last joint state logged before it");
        r.real("log_time", log_time, "s", "lcm-logger receive time since the recording's first event");
        r.integer("utime", m->utime, "µs", "HAL clock");
        r.integer("instance", m->instance, "", "the HAL's random id");
        r.integer("state", m->state, "", "hal_status_t.STATE_*");
        r.text("state_name", hal_state_name(m->state, "unknown"));
        r.text("state_reason", m->state_reason);
        r.integer("lease", m->lease);
        r.text("lease_holder", m->lease_holder);
        for (int i = 0; i < n; ++i) r.integer(j("drive_state", i), m->drive_state[i], "", "DRIVE_*");
        for (int i = 0; i < n; ++i)
          r.integer(j("drive_fault", i), m->drive_fault[i], "", "CiA 402 error code, 0 = none");
        r.integer("ft_status", m->ft_status, "", "wrench_t.STATUS_*");
        r.integer("cycles", m->cycles);
        r.integer("commands_accepted", m->commands_accepted);
        r.integer("rejected_foreign_lease", m->rejected_foreign_lease);
        r.integer("rejected_joint_count", m->rejected_joint_count);
        r.integer("rejected_non_finite", m->rejected_non_finite);
        r.integer("rejected_stale", m->rejected_stale);
        r.integer("rejected_not_enabled", m->rejected_not_enabled);
        r.integer("malformed_messages", m->malformed_messages);
        r.integer("watchdog_trips", m->watchdog_trips);
        r.integer("limit_trips", m->limit_trips);
        r.integer("torque_saturations", m->torque_saturations);
        r.integer("rate_limited", m->rate_limited);
        r.integer("contact_trips", m->contact_trips);
        r.integer("overruns", m->overruns);
        r.real("period_p50", m->period_p50_us * kUs, "s", "cycle period, last status interval");
        r.real("period_p99", m->period_p99_us * kUs, "s");
        r.real("period_max", m->period_max_us * kUs, "s");
        r.real("jitter_p99", m->jitter_p99_us * kUs, "s", "p99 of |wake-up − deadline|");
        r.real("cmd_latency_p50", m->cmd_latency_p50_us * kUs, "s", "state publish → command receipt");
        r.real("cmd_latency_p99", m->cmd_latency_p99_us * kUs, "s");
        r.real("cmd_latency_max", m->cmd_latency_max_us * kUs, "s");
        r.text("limit_joint", m->limit_joint);
        r.text("last_error", m->last_error);
        r.integer("request_id", m->request_id);
        r.integer("request_ok", m->request_ok);
        r.text("request_message", m->request_message);
        r.integer("run_to", m->run_to);
        r.integer("paused", m->paused);
        r.integer("tpdo_on_time", m->tpdo_on_time);
        r.integer("tpdo_late", m->tpdo_late);
        r.integer("tpdo_missing", m->tpdo_missing);
        r.integer("tpdo_longest_streak", m->tpdo_longest_streak);
        r.real("sample_age_max", m->sample_age_max_us * kUs, "s", "oldest sample a cycle used");
        r.real("sync_period_p50", m->sync_period_p50_us * kUs, "s", "SYNC period over the whole run (CAN)");
        r.real("sync_period_p99", m->sync_period_p99_us * kUs, "s");
        r.real("sync_period_max", m->sync_period_max_us * kUs, "s");
        r.integer("stale_feedback_trips", m->stale_feedback_trips);
        r.integer("other_owner_heard", m->other_owner_heard);
        r.text("other_owner", m->other_owner);
        continue;
      }
      case 6: {
        auto m = channels::decode<supervisor_request_t>(d, size);
        if (!m) break;
        Row r(t);
        r.real("t", now, "s", "HAL time of the last joint state logged before it");
        r.real("log_time", log_time, "s", "lcm-logger receive time since the recording's first event");
        r.integer("utime", m->utime, "µs", "sender's wall clock");
        r.integer("request_id", m->request_id);
        r.integer("kind", m->kind, "", "supervisor_request_t kind constant");
        r.text("kind_name", supervisor_request_name(m->kind));
        r.text("controller", m->controller);
        r.text("path", m->path);
        r.real("blend_time", m->blend_time, "s", "cross-fade; < 0 = the supervisor's default");
        r.text("param_name", m->param_name);
        r.real("param_value", m->param_value, "", "in the parameter's own unit (param_info_t.unit)");
        continue;
      }
      case 7: {
        auto m = channels::decode<hal_request_t>(d, size);
        if (!m) break;
        Row r(t);
        r.real("t", now, "s", "HAL time of the last joint state logged before it");
        r.real("log_time", log_time, "s", "lcm-logger receive time since the recording's first event");
        r.integer("utime", m->utime, "µs", "sender's wall clock");
        r.integer("request_id", m->request_id);
        r.integer("kind", m->kind, "", "hal_request_t kind constant");
        r.text("kind_name", hal_request_name(m->kind));
        r.text("requester", m->requester);
        r.integer("lease", m->lease);
        r.integer("steps", m->steps, "", "RUN_TO: plant steps to run to");
        continue;
      }
    }
    // A `break` above: the message did not decode. Another version of the type (its fingerprint
    // differs) is the usual cause with an old recording; say so, it is what the user can act on.
    ++t.malformed;
    const int64_t expected = type_hash(k);
    if (ev.data.size() >= 8) {
      uint64_t got = 0;
      for (int b = 0; b < 8; ++b) got = (got << 8) | ev.data[b];
      if (static_cast<int64_t>(got) != expected) {
        char note[256];
        std::snprintf(note, sizeof note,
                      "fingerprint 0x%016llx, not this build's 0x%016llx of %s: recorded with another version of "
                      "lcmtypes/*.lcm (export it with the torquelab that recorded it)",
                      static_cast<unsigned long long>(got), static_cast<unsigned long long>(expected), t.type.c_str());
        t.malformed_note = note;
        continue;
      }
    }
    if (t.malformed_note.empty()) t.malformed_note = "truncated, or a field's length runs past the message";
  }

  // Metadata: what the recording (and the run's sidecar, if any) carries; nothing invented.
  auto& md = out.metadata;
  auto one_or_list = [](const std::set<std::string>& s, const std::string& why) -> nlohmann::ordered_json {
    if (s.empty()) return not_recorded(why);
    if (s.size() == 1) return *s.begin();
    return nlohmann::ordered_json(std::vector<std::string>(s.begin(), s.end()));
  };
  md["recording"] = log.path;
  md["recording_bytes"] = log.size_bytes;
  md["events"] = log.events.size();
  if (!log.events.empty()) {
    md["start_utc"] = iso_utc(log.events.front().timestamp_us);
    md["duration_s"] = (log.events.back().timestamp_us - log0) * kUs;  // wall clock (lcm-logger's)
  }
  if (t0_utime) md["hal_time_s"] = last_state_t;
  md["robot"] = one_or_list(robots, "no HAL or supervisor status in the recording");
  md["backend"] = one_or_list(backends, "no HAL status in the recording");
  md["num_joints"] = n;
  md["ft_frame"] = one_or_list(ft_frames, "no F/T messages in the recording");
  {
    auto& h = md["hal"];
    h = nlohmann::ordered_json::array();
    for (const auto& [id, who] : hal_who) h.push_back("instance " + id + ": " + who);
    auto& s = md["supervisor"];
    s = nlohmann::ordered_json::array();
    for (const auto& [id, who] : sup_who) s.push_back("instance " + id + ": " + who);
  }
  const std::string no_sidecar =
      "no RUN.run.json beside the recording: it was not made by `torquelab experiment` (or by one older than "
      "the sidecar)";
  const bool sidecar = run_info.is_object();
  auto from_run = [&](const char* key) -> nlohmann::ordered_json {
    if (!sidecar) return not_recorded(no_sidecar);
    if (!run_info.contains(key)) return not_recorded(std::string("the run's sidecar has no '") + key + "'");
    return run_info.at(key);
  };
  md["experiment_file"] = from_run("experiment_file");
  md["experiment"] = from_run("experiment");
  md["hal_mode"] = from_run("mode");
  md["git_describe"] = from_run("git_describe");
  md["command_line"] = from_run("command_line");
  if (sidecar) md["run_info"] = run_info;  // the whole sidecar: the experiment's text, host, start time, ...
  md["controllers"] =
      plugins.empty() ? nlohmann::ordered_json(not_recorded("no supervisor status in the recording")) : plugins;
  md["time"] =
      "t (s): HAL time (joint_state_t.utime) since the recording's first joint state, whose utime is t0_utime; "
      "JOINT_COMMAND rows: the time of the state they answer; other channels: of the last joint state logged "
      "before them. log_time (s): lcm-logger's receive clock since the first event.";
  md["t0_utime"] = t0_utime ? nlohmann::ordered_json(*t0_utime) : nlohmann::ordered_json(nullptr);
  md["problems"] = log.problems;
  auto& ch = md["channels"];
  ch = nlohmann::ordered_json::object();
  for (const Table& t : out.tables) {
    auto& c = ch[t.channel];
    c["type"] = t.type;
    c["rows"] = t.rows;
    c["malformed"] = t.malformed;
    if (t.malformed) c["malformed_note"] = t.malformed_note;
    if (t.skipped) c["skipped"] = t.skipped, c["note"] = t.note;
    auto& cols = c["columns"];
    cols = nlohmann::ordered_json::array();
    for (const Column& col : t.columns)
      cols.push_back({{"name", col.name}, {"unit", col.unit}, {"description", col.description}});
  }
  if (!unknown.empty()) {
    auto& u = md["channels_not_exported"];
    for (const auto& [name, count] : unknown) u[name] = count;
  }
  return out;
}

}  // namespace torquelab::cli
