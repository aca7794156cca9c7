// The HAL's LCM side, kept thin: subscribe to <P>_JOINT_COMMAND and <P>_HAL_REQUEST, decode
// each buffer (channels::decode: a short, truncated or foreign-fingerprint buffer is dropped
// and counted, never trusted), hand the decoded message to a Sink; publish state, wrench and
// status. No safety decision is taken here.
#pragma once

#include <lcm/lcm-cpp.hpp>

#include <cstdint>
#include <string>

#include "hal/timing.h"
#include "torquelab/hal_request_t.hpp"
#include "torquelab/hal_status_t.hpp"
#include "torquelab/joint_command_t.hpp"
#include "torquelab/joint_state_t.hpp"
#include "torquelab/wrench_t.hpp"

namespace torquelab::hal {

class HalLcm {
 public:
  class Sink {
   public:
    virtual ~Sink() = default;
    virtual void on_command(const joint_command_t& command) = 0;
    virtual void on_request(const hal_request_t& request) = 0;
    virtual void on_malformed(const std::string& /*what*/) {}
    /// A status on <P>_HAL_STATUS from another HAL (not `instance`).
    virtual void on_other_hal(const hal_status_t& /*status*/) {}
  };

  /// Also listens on <P>_HAL_STATUS for another HAL's: a status whose instance is not
  /// `instance` (this HAL's own, looped back by LCM, are recognised without decoding).
  /// Throws std::runtime_error when the LCM instance is not good (bad URL, no multicast route).
  HalLcm(lcm::LCM& lcm, const std::string& prefix, Sink& sink, int64_t instance = 0);
  ~HalLcm();
  HalLcm(const HalLcm&) = delete;
  HalLcm& operator=(const HalLcm&) = delete;

  /// Handles every message already pending, returns how many.
  int drain();
  /// Handles messages until `deadline_ns` (monotonic) or until `stop()` returns true (checked
  /// after every batch of messages and every wake-up).
  template <typename Stop>
  void wait_until(int64_t deadline_ns, Stop stop);

  void publish(const joint_state_t& m) { lcm_.publish(state_channel_, &m); }
  void publish(const wrench_t& m) { lcm_.publish(ft_channel_, &m); }
  void publish(const hal_status_t& m) { lcm_.publish(status_channel_, &m); }

  int64_t malformed() const { return malformed_command_ + malformed_request_; }
  int64_t malformed_command() const { return malformed_command_; }
  int64_t malformed_request() const { return malformed_request_; }
  const std::string& last_error() const { return last_error_; }

 private:
  void on_command_raw(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void on_request_raw(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void on_status_raw(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  bool wait_fd(int64_t timeout_ns);

  lcm::LCM& lcm_;
  Sink& sink_;
  std::string state_channel_, ft_channel_, status_channel_;
  lcm::Subscription* command_sub_ = nullptr;
  lcm::Subscription* request_sub_ = nullptr;
  lcm::Subscription* status_sub_ = nullptr;
  int64_t instance_ = 0;
  int64_t malformed_command_ = 0, malformed_request_ = 0;
  std::string last_error_;
};

template <typename Stop>
void HalLcm::wait_until(int64_t deadline_ns, Stop stop) {
  // What is queued at the call shows on the descriptor (LCM keeps it readable while its queue
  // is not empty), so the first system call is the wait itself: no drain between the state's
  // publish and the wait for its answer.
  for (;;) {
    if (stop()) return;
    const int64_t left = deadline_ns - monotonic_ns();
    if (left <= 0) {
      drain();  // what came in the last instant, as a wait that had drained at its deadline
      return;
    }
    // Readable: the message that woke the loop is handled at once (no second poll before it:
    // the command's latency ends in its handler), then any others behind it.
    if (wait_fd(left)) {
      lcm_.handle();
      drain();
    }
  }
}

}  // namespace torquelab::hal
