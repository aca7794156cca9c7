// A recording (lcm-logger file) as the viewer replays it: the events of the viewer's channels in
// memory, a cursor that folds them into a ViewState up to a time, and the phases (which controller
// was active when) for the time slider.
//
// Time: the HAL's clock, seconds since the recording's first joint state (joint_state_t.utime:
// simulated time in lockstep, so an experiment's "wait 2 s" is 2 s on the slider however fast the
// lockstep ran). Every other message sits at the time of the last joint state the logger received
// before it; so the slider at t shows the last joint state with utime ≤ first + t, and every other
// channel's newest message as the logger had it then.
#pragma once

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "view_state.h"

namespace torquelab::viewer {

/// Not a recording, or unreadable: the message names the file and what was expected.
class RecordingError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Phase {
  double t0 = 0, t1 = 0;   // s since the first event
  std::string controller;  // supervisor_status_t.active (a blend shows as "a → b")
};

class Recording {
 public:
  /// Reads `path` with LCM's lcm::LogFile, keeping the events of prefix's channels. Throws
  /// RecordingError for a missing file, a file that does not begin with an LCM log record, or one
  /// with no event on the viewer's channels.
  Recording(const std::filesystem::path& path, const std::string& prefix);

  double duration_s() const { return duration_s_; }
  int64_t start_us() const { return start_us_; }
  const std::vector<Phase>& phases() const { return phases_; }
  size_t num_events() const { return events_.size(); }
  const std::string& robot() const { return robot_; }  // from the first HAL status, "" if none

  /// The state at t (s, clamped to [0, duration]): every event at time ≤ t folded in order.
  /// Forward moves fold only the new events; a move back starts from the last checkpoint (a copy
  /// of the state kept every kCheckpointEvery events) before t, so a seek costs at most that many
  /// folds.
  const ViewState& seek(double t_s);
  /// The clock fold() used (µs): the logger's first time stamp + the time axis.
  int64_t now_us() const { return start_us_ + cursor_us_; }

 private:
  // Memory: the messages' bytes back to back plus 24 bytes per event: about 0.4 KiB per 1 kHz cycle
  // of iiwa14 (joint state 253 B, wrench 87 B), 1.4 GiB per hour of recording.
  struct Event {
    int64_t t_us;     // on the time axis above, µs
    uint64_t offset;  // into bytes_
    uint32_t size;
    uint8_t channel;  // index into channels_
  };
  struct Checkpoint {
    size_t next;  // events folded into `state`
    ViewState state;
  };
  static constexpr size_t kCheckpointEvery = 20000;
  void fold_next();
  std::string prefix_;
  std::vector<std::string> channels_;
  std::vector<uint8_t> bytes_;
  std::vector<Event> events_;
  std::vector<Checkpoint> checkpoints_;
  std::vector<Phase> phases_;
  std::string robot_;
  int64_t start_us_ = 0;
  double duration_s_ = 0;
  ViewState state_;
  size_t next_ = 0;         // first event not folded
  int64_t cursor_us_ = -1;  // the time state_ is at
};

}  // namespace torquelab::viewer
