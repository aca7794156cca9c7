// Hub: the userspace stand-in for a CAN bus on machines without kernel CAN
// (reference/can.md §12; wire convention in hub_protocol.h). One hub serves one bus name on
// an abstract AF_UNIX SOCK_SEQPACKET address; HubPort is its client.
//
// What it does with every 16-byte record a client sends:
//   - copies it (with __pad = 0) to every other connected client;
//   - echoes it to the sender with __pad = kOwnEchoMarker (HubPort keeps it only with recv-own);
//   - never blocks: a client whose receive queue is full loses the record, and the loss is
//     counted for that client (frames_dropped / echoes_dropped).
// A record that is not 16 bytes, or whose len is above 8 (a frame the kernel would refuse to
// send), is dropped and counted as malformed.
// Error frames (CAN_ERR_FLAG) are records like any other, so a test "controller" client injects
// them and every client sees them; HubPort applies its error mask. Filtering happens in the
// port, so a client that does not drain also loses frames it would have filtered out.
// Not modelled: arbitration, ACK, bit timing, bus-off.
//
// Threading: the loop runs on its own thread between start() and stop(). stats() and
// client_count() may be called from any thread. A zero-length record reads as end of
// connection (SEQPACKET cannot tell them apart), so the client is disconnected.
#pragma once

#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace torquelab::can {

struct HubClientStats {
  uint64_t id = 0;                 // 0, 1, 2 … in order of connection, never reused
  bool connected = true;
  uint64_t frames_received = 0;    // valid records this client sent to the hub
  uint64_t frames_delivered = 0;   // records queued to this client (copies and echoes)
  uint64_t frames_dropped = 0;     // other clients' frames lost: this client's queue was full
  uint64_t echoes_dropped = 0;     // own echoes lost: this client's queue was full
  uint64_t malformed = 0;          // records from this client that were not 16 bytes, or len > 8
};

class Hub {
 public:
  // Bind and listen on the bus's address. Throws std::invalid_argument for a bad bus name,
  // CanPortError if the address is taken (another hub serves the bus) or a call fails.
  explicit Hub(std::string bus);
  ~Hub();  // stop()s and closes every connection
  Hub(const Hub&) = delete;
  Hub& operator=(const Hub&) = delete;

  void start();  // run the loop on an internal thread (no-op if running)
  void stop();   // idempotent; joins the thread. Connections stay open until destruction.

  const std::string& bus() const { return bus_; }
  std::size_t client_count() const;          // currently connected
  std::vector<HubClientStats> stats() const;  // every client seen, in connection order

 private:
  struct Client {
    int fd = -1;
    std::size_t stats_index = 0;
  };
  void loop();
  void accept_clients();
  bool drain(std::size_t client);  // false: the client disconnected
  void forward(std::size_t from, const unsigned char* record);
  bool deliver(std::size_t to, const void* frame);  // false: the client's queue was full
  void disconnect(std::size_t client);
  void remove_disconnected();

  std::string bus_;
  int listen_fd_ = -1;
  int wake_fd_ = -1;     // eventfd: stop() wakes the loop
  std::thread thread_;
  std::vector<Client> clients_;  // loop thread only
  mutable std::mutex mutex_;     // guards stats_
  std::vector<HubClientStats> stats_;
};

}  // namespace torquelab::can
