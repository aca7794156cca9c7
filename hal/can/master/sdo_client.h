// SDO client of the CANopen master (docs/canopen.md §3): one pending expedited transfer per
// server node, a timeout, no retries. Every failure — server abort, timeout, malformed reply —
// becomes one message naming the node, the object index:subindex, what was sent and what came
// back, e.g.
//   node 5: writing 0x6060:00 = 10 (CST) refused: abort 0x06090030 invalid value for the
//   parameter [sent 605#2F6060000A000000, got 585#8060600030000906]
//
// Two layers:
//   SdoChannel  one server, pure: frames in, frames out, time passed in (used by Bringup and
//               by tests directly on frames).
//   SdoClient   a SdoChannel per node over a CanPort (sends the requests and client aborts).
// Neither is meant for the real-time path (they allocate for messages); configure in NMT
// pre-operational or between cycles.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "hal/can/canopen/sdo.h"
#include "hal/can/port/can_port.h"

namespace torquelab::can::master {

/// The end of one transfer.
struct SdoCompletion {
  canopen::SdoRequest request;
  canopen::SdoResult result;
  std::string purpose;                    // e.g. "CST", "rated torque" (may be empty)
  can_frame sent{};                       // the request frame
  std::optional<can_frame> reply;         // nullopt on timeout
  std::optional<can_frame> client_abort;  // the abort the client must send, if any
  std::string error;                      // empty when result.ok()
  bool ok() const { return result.ok(); }
};

/// "writing 0x6060:00 = 10 (CST)" / "reading 0x6076:00 (rated torque)".
std::string describe_sdo_request(const canopen::SdoRequest& r, const std::string& purpose);

/// The failure message of a completed transfer (see the header comment); empty when ok.
std::string sdo_failure_message(const canopen::SdoRequest& r, const canopen::SdoResult& res, const std::string& purpose,
                                const can_frame& sent, const std::optional<can_frame>& reply);

/// One outstanding transfer to one server. Times: monotonic ns from any origin.
class SdoChannel {
 public:
  explicit SdoChannel(int64_t timeout_ns = 300'000'000) : transfer_(timeout_ns) {}

  /// Starts `r`; returns the request frame to send. Pre: !pending().
  can_frame start(const canopen::SdoRequest& r, int64_t now_ns, std::string purpose = {});
  bool pending() const { return transfer_.pending(); }
  const canopen::SdoRequest& request() const { return transfer_.request(); }

  /// nullopt when `f` is not an SDO response of this server or nothing is pending.
  std::optional<SdoCompletion> on_frame(const can_frame& f);
  /// nullopt while within the timeout; then the transfer ends TimedOut (client abort 0x05040000).
  std::optional<SdoCompletion> check_timeout(int64_t now_ns);

 private:
  SdoCompletion complete(canopen::SdoTransfer::Event&& e, std::optional<can_frame> reply);
  canopen::SdoTransfer transfer_;
  std::string purpose_;
  can_frame sent_{};
};

/// SdoChannels over a port, one per node, created on first use.
class SdoClient {
 public:
  explicit SdoClient(CanPort& port, int64_t timeout_ns = 300'000'000) : port_(port), timeout_ns_(timeout_ns) {}

  /// Sends `r`. Returns an error message (naming node and object) when a transfer to the node
  /// is already pending or the port refuses the frame; nullopt when sent.
  std::optional<std::string> start(const canopen::SdoRequest& r, int64_t now_ns, std::string purpose = {});
  bool pending(int node) const;
  /// Offers a received frame; returns the completion it caused (and sends the client abort a
  /// malformed reply calls for).
  std::optional<SdoCompletion> on_frame(const can_frame& f);
  /// Ends every transfer past its timeout (sending the client aborts).
  std::vector<SdoCompletion> check_timeouts(int64_t now_ns);

 private:
  void send_abort(const SdoCompletion& c);
  CanPort& port_;
  int64_t timeout_ns_;
  std::map<int, SdoChannel> channels_;
};

}  // namespace torquelab::can::master
