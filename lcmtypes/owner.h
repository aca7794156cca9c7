// One owner per arm on an LCM network. Two HALs on one prefix both publish <P>_JOINT_STATE and
// both take <P>_JOINT_COMMAND; two supervisors both ask for the lease. Nothing moves then, but
// nothing works and nothing says why. So each HAL and each supervisor carries an identity in
// its status (instance id, host, pid), listens before it starts for another one on its
// channels, and keeps listening while it runs.
//
// The instance id is the status's first field: a process recognises its own status, which LCM
// loops back to it, from 16 bytes, without decoding (and allocating) every one.
#pragma once

#include <lcm/lcm-cpp.hpp>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstring>
#include <optional>
#include <random>
#include <string>

#include "lcmtypes/channels.h"
#include "torquelab/hal_status_t.hpp"
#include "torquelab/joint_state_t.hpp"
#include "torquelab/supervisor_status_t.hpp"

namespace torquelab::owner {

struct Identity {
  int64_t instance = 0;  // random, never 0
  std::string host;
  int32_t pid = 0;
};

/// A fresh identity for this process: a random instance id, its hostname and pid.
inline Identity make_identity() {
  Identity id;
  std::random_device rd;
  std::mt19937_64 g((uint64_t{rd()} << 32) ^ rd() ^
                    static_cast<uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count()));
  do id.instance = static_cast<int64_t>(g());
  while (id.instance == 0);
  char host[256] = {};
  if (::gethostname(host, sizeof host - 1) != 0) std::strcpy(host, "?");
  id.host = host;
  id.pid = static_cast<int32_t>(::getpid());
  return id;
}

inline int64_t read_be64(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | p[i];
  return static_cast<int64_t>(v);
}

/// The instance id of an encoded T (hal_status_t, supervisor_status_t): the 8 bytes after the
/// type's fingerprint. nullopt when the buffer is shorter or carries another fingerprint.
template <typename T>
std::optional<int64_t> peek_instance(const void* data, int64_t size) {
  if (!data || size < 16) return std::nullopt;
  const auto* p = static_cast<const uint8_t*>(data);
  if (read_be64(p) != T::getHash()) return std::nullopt;
  return read_be64(p + 8);
}

inline std::string describe(const hal_status_t& m) {
  return "robot '" + m.robot + "', backend " + m.backend + ", host " + m.host + ", pid " + std::to_string(m.pid);
}
inline std::string describe(const supervisor_status_t& m) {
  return "robot '" + m.robot + "', host " + m.host + ", pid " + std::to_string(m.pid);
}

/// Listens on `url` for `seconds` for another HAL on `prefix`: its <P>_HAL_STATUS, or failing
/// that any <P>_JOINT_STATE (a HAL of an older version, or a log replayed onto the channels).
/// Returns what was heard, "" if nothing. Throws std::runtime_error when LCM cannot start.
std::string listen_for_hal(const std::string& url, const std::string& prefix, double seconds);
/// The same for another supervisor: its <P>_SUPERVISOR_STATUS.
std::string listen_for_supervisor(const std::string& url, const std::string& prefix, double seconds);

namespace detail {
struct Heard {
  std::string status, state;
  void on_hal(const lcm::ReceiveBuffer* rb, const std::string& channel) {
    if (!status.empty()) return;
    if (auto m = channels::decode<hal_status_t>(rb->data, rb->data_size))
      status = "a HAL on " + channel + " (" + describe(*m) + ")";
    else
      status = "a message on " + channel + " that is not a torquelab.hal_status_t of this version";
  }
  void on_supervisor(const lcm::ReceiveBuffer* rb, const std::string& channel) {
    if (!status.empty()) return;
    if (auto m = channels::decode<supervisor_status_t>(rb->data, rb->data_size))
      status = "a supervisor on " + channel + " (" + describe(*m) + ")";
    else
      status = "a message on " + channel + " that is not a torquelab.supervisor_status_t of this version";
  }
  void on_state(const lcm::ReceiveBuffer*, const std::string& channel) {
    if (state.empty()) state = "joint states on " + channel + " (another HAL, or a log replayed onto it)";
  }
};
inline std::string listen(const std::string& url, const std::string& status_channel, const std::string& state_channel,
                          bool hal, double seconds) {
  lcm::LCM lcm(url);
  if (!lcm.good()) throw std::runtime_error("LCM could not be initialised at '" + url + "'");
  Heard h;
  lcm.subscribe(status_channel, hal ? &Heard::on_hal : &Heard::on_supervisor, &h);
  if (!state_channel.empty()) lcm.subscribe(state_channel, &Heard::on_state, &h);
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (h.status.empty()) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - std::chrono::steady_clock::now());
    if (left.count() <= 0) break;
    lcm.handleTimeout(static_cast<int>(left.count()) + 1);
  }
  return !h.status.empty() ? h.status : h.state;
}
}  // namespace detail

inline std::string listen_for_hal(const std::string& url, const std::string& prefix, double seconds) {
  return detail::listen(url, channels::hal_status(prefix), channels::joint_state(prefix), true, seconds);
}
inline std::string listen_for_supervisor(const std::string& url, const std::string& prefix, double seconds) {
  return detail::listen(url, channels::supervisor_status(prefix), "", false, seconds);
}

}  // namespace torquelab::owner
