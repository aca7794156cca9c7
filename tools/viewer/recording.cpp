#include "recording.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

#include <lcm/lcm-cpp.hpp>

#include "lcmtypes/channels.h"

namespace torquelab::viewer {

Recording::Recording(const std::filesystem::path& path, const std::string& prefix) : prefix_(prefix) {
  std::ifstream probe(path, std::ios::binary);
  if (!probe) throw RecordingError("recording '" + path.string() + "': cannot open it (no such file, or unreadable)");
  unsigned char magic[4] = {0, 0, 0, 0};
  probe.read(reinterpret_cast<char*>(magic), 4);
  // lcm-logger's event log: every record begins with the sync word 0xEDA1DA01 (big-endian).
  if (probe.gcount() != 4 || magic[0] != 0xED || magic[1] != 0xA1 || magic[2] != 0xDA || magic[3] != 0x01)
    throw RecordingError("recording '" + path.string() +
                         "': not an LCM log (expected the sync word 0xEDA1DA01 of an lcm-logger file at byte 0)");
  lcm::LogFile log(path.string(), "r");
  if (!log.good()) throw RecordingError("recording '" + path.string() + "': LCM cannot read it");
  channels_ = {channels::joint_state(prefix), channels::ft(prefix), channels::hal_status(prefix),
               channels::supervisor_status(prefix), channels::setpoint(prefix)};
  const auto& chans = channels_;
  // The time axis: the HAL's clock (joint_state_t.utime, simulated time in lockstep) since the
  // first joint state; every other message at the time of the last joint state before it. A HAL
  // restarted within the recording (its clock going back) continues the axis 1 ms on.
  bool have_start = false;
  int64_t base = -1, prev_utime = 0, offset = 0, t_now = 0;
  while (const lcm::LogEvent* e = log.readNextEvent()) {
    int ch = -1;
    for (size_t i = 0; i < chans.size(); ++i)
      if (e->channel == chans[i]) ch = static_cast<int>(i);
    if (ch < 0) continue;
    if (!have_start) start_us_ = e->timestamp, have_start = true;
    const auto* b = static_cast<const uint8_t*>(e->data);
    if (ch == 0) {
      if (auto js = channels::decode<joint_state_t>(e->data, e->datalen)) {
        if (base < 0) {
          base = js->utime;
        } else if (js->utime < prev_utime) {
          offset = t_now + 1000;
          base = js->utime;
        }
        prev_utime = js->utime;
        t_now = offset + (js->utime - base);
      }
    }
    events_.push_back({t_now, bytes_.size(), static_cast<uint32_t>(e->datalen), static_cast<uint8_t>(ch)});
    bytes_.insert(bytes_.end(), b, b + e->datalen);
  }
  if (events_.empty())
    throw RecordingError("recording '" + path.string() + "': no message on " + prefix + "_JOINT_STATE, " + prefix +
                         "_FT, " + prefix + "_HAL_STATUS, " + prefix + "_SUPERVISOR_STATUS or " + prefix +
                         "_SETPOINT (another --prefix?)");
  duration_s_ = events_.back().t_us * 1e-6;

  // Phases: runs of the same active controller (a blend is its own phase).
  for (const auto& e : events_) {
    const uint8_t* data = bytes_.data() + e.offset;
    if (e.channel == 2 && robot_.empty()) {
      if (auto h = channels::decode<hal_status_t>(data, e.size)) robot_ = h->robot;
    }
    if (e.channel != 3) continue;
    auto s = channels::decode<supervisor_status_t>(data, e.size);
    if (!s) continue;
    const std::string name = s->blending_to.empty() ? s->active : s->active + " → " + s->blending_to;
    const double t = e.t_us * 1e-6;
    if (!phases_.empty() && phases_.back().controller == name) {
      phases_.back().t1 = t;
    } else {
      if (!phases_.empty()) phases_.back().t1 = t;
      phases_.push_back({t, t, name});
    }
  }
  if (!phases_.empty()) phases_.back().t1 = duration_s_;
  state_.prefix = prefix_;
}

void Recording::fold_next() {
  const Event& e = events_[next_++];
  fold(state_, channels_[e.channel], bytes_.data() + e.offset, e.size, start_us_ + e.t_us);
  if (next_ % kCheckpointEvery == 0 && checkpoints_.size() < next_ / kCheckpointEvery)
    checkpoints_.push_back({next_, state_});
}

const ViewState& Recording::seek(double t_s) {
  if (!std::isfinite(t_s)) t_s = 0;
  t_s = std::clamp(t_s, 0.0, duration_s_);
  const int64_t t_us = std::llround(t_s * 1e6);
  if (t_us < cursor_us_) {
    // Back to the newest checkpoint whose events all lie at or before t (the time axis never
    // decreases along the file), else the beginning.
    const Checkpoint* from = nullptr;
    for (const auto& c : checkpoints_) {
      if (events_[c.next - 1].t_us > t_us) break;
      from = &c;
    }
    if (from) {
      state_ = from->state;
      next_ = from->next;
    } else {
      state_ = ViewState{};
      state_.prefix = prefix_;
      next_ = 0;
    }
  }
  while (next_ < events_.size() && events_[next_].t_us <= t_us) fold_next();
  cursor_us_ = t_us;
  return state_;
}

}  // namespace torquelab::viewer
