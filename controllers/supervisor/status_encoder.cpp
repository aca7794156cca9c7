#include "controllers/supervisor/status_encoder.h"

namespace torquelab::supervisor {

supervisor_status_t encode_status(const Status& st, const NodeFacts& f) {
  supervisor_status_t m{};
  m.instance = f.id.instance;
  m.host = f.id.host;
  m.pid = f.id.pid;
  m.utime = f.utime;
  m.robot = f.robot;
  m.commanding = f.commanding;
  m.lease = f.lease;
  m.active = st.active;
  m.blending_to = st.blending_to;
  m.blend_progress = st.blend_progress;
  m.fallback_reason = !f.note.empty() && st.fallback_reason.empty() ? f.note : st.fallback_reason;
  m.state_stale = f.stale;
  m.plugins.reserve(st.plugins.size());
  for (const PluginStatus& p : st.plugins) {
    plugin_info_t& pi = m.plugins.emplace_back();  // filled in place (gcc 12 -O3 saw a copy's int as uninitialised)
    pi.name = p.name;
    pi.version = p.version;
    pi.load_generation = p.generation;
    pi.path = p.path;
    pi.needs = p.needs;
    pi.unavailable = p.unavailable;
    pi.params.reserve(p.params.size());
    for (const ParamStatus& ps : p.params) {
      param_info_t& q = pi.params.emplace_back();
      q.name = ps.spec.name;
      q.value = ps.value;
      q.default_value = ps.spec.default_value;
      q.min_value = ps.spec.min_value;
      q.max_value = ps.spec.max_value;
      q.unit = ps.spec.unit;
      q.description = ps.spec.description;
    }
    pi.num_params = static_cast<int32_t>(pi.params.size());
  }
  m.num_plugins = static_cast<int32_t>(m.plugins.size());
  m.cycles = st.cycles;
  m.overruns = st.overruns;
  m.compute_p50_us = st.compute_us.p50;
  m.compute_p99_us = st.compute_us.p99;
  m.compute_max_us = st.compute_us.max;
  m.max_torque_step = st.max_torque_step;
  m.latency_p50_us = f.latency_us.p50;
  m.latency_p99_us = f.latency_us.p99;
  m.latency_max_us = f.latency_us.max;
  m.fallbacks = st.fallbacks;
  m.rate_limited_cycles = st.rate_limited_cycles;
  m.commands_published = f.commands_published;
  m.malformed_messages = f.malformed_messages;
  m.last_error = f.last_error;
  m.request_id = f.request_id;
  m.request_ok = f.request_ok;
  m.request_message = f.request_message;
  m.request_utime = f.request_utime;
  m.other_owner_heard = f.other_owner_heard;
  m.other_owner = f.other_owner;
  return m;
}

}  // namespace torquelab::supervisor
