// What the viewer shows, as one value: the newest message of every channel it reads, folded into
// a ViewState, and that state as the JSON frame the page draws. No I/O, no clock, no LCM transport:
// the live path (LCM subscriptions) and the replay path (a recording) feed the same fold, so a
// recording is drawn exactly as the running stack was.
//
// Channels (lcmtypes/channels.h, prefix P): P_JOINT_STATE, P_FT, P_HAL_STATUS,
// P_SUPERVISOR_STATUS, P_SETPOINT. A buffer that does not decode as its channel's type is counted
// per channel and named in `last_error`; it changes nothing else.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "torquelab/hal_status_t.hpp"
#include "torquelab/joint_state_t.hpp"
#include "torquelab/setpoint_t.hpp"
#include "torquelab/supervisor_status_t.hpp"
#include "torquelab/wrench_t.hpp"

namespace torquelab::viewer {

/// A tip pose goal (setpoint_t POSE or POSE_RPY), base frame: position m, unit quaternion (w x y z).
struct PoseGoal {
  int64_t request_id = 0;
  double xyz[3] = {0, 0, 0};
  double quat_wxyz[4] = {1, 0, 0, 0};
};

struct ViewState {
  std::string prefix = "ARM";
  std::optional<joint_state_t> joint_state;
  std::optional<wrench_t> wrench;
  std::optional<hal_status_t> hal;
  std::optional<supervisor_status_t> supervisor;
  std::optional<PoseGoal> goal;  // while a pose goal is active (cleared by a joint goal, a refusal, hold)
  // Receive times on the caller's clock (µs); 0 = never.
  int64_t joint_state_at_us = 0, wrench_at_us = 0, hal_at_us = 0, supervisor_at_us = 0;
  // The newest fallback the supervisor reported, kept after its status clears it.
  std::string last_fallback;
  int64_t last_fallback_at_us = 0;
  int64_t hal_restarts = 0;  // HAL instance id changes seen (the stack restarted)
  // Input accounting, per channel name.
  std::map<std::string, int64_t> received, malformed;
  std::string last_error;  // newest malformed buffer: channel, size, what was expected
};

/// Folds one LCM buffer received at `now_us` on `channel` into `s`. Channels that are not the
/// viewer's are ignored (returns false); a malformed buffer is counted (returns true).
bool fold(ViewState& s, const std::string& channel, const void* data, int64_t size, int64_t now_us);

/// Quaternion (w x y z) of R = Rz(yaw) Ry(pitch) Rx(roll) (URDF's rpy convention).
void rpy_to_quat(double roll, double pitch, double yaw, double q_wxyz[4]);

/// The frame the page draws, at `now_us` on the same clock as fold()'s. `stale_after_us`: no joint
/// state for longer than this → "no_state" true and the age given.
nlohmann::json to_frame(const ViewState& s, int64_t now_us, int64_t stale_after_us);

/// Name of a hal_status_t.STATE_* value ("enabled", …; "state 9" for an unknown one).
std::string hal_state_name(int state);

}  // namespace torquelab::viewer
