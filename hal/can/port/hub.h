// Hub: the userspace stand-in for a CAN bus on machines without kernel CAN
// (docs/canopen.md §12; wire convention in hub_protocol.h). One hub serves one bus name on
// an abstract AF_UNIX SOCK_SEQPACKET address; HubPort is its client.
//
// What it does with every 16-byte record a client sends:
//   - copies it (with __pad = 0) to every other connected client;
//   - echoes it to the sender with __pad = kOwnEchoMarker (HubPort keeps it only with recv-own);
//     as on a SocketCAN bus, a sender that reads its echo knows every other client has the frame
//     in its queue: flush() sends an echo only after everything queued before it, for any client;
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
//
// Without its thread (never start()ed), the owner services the hub from its own loop:
// poll the descriptors of poll_fds(), then service() (accept, relay what arrived). An owner
// that is itself on the bus — the arm emulator — takes local_port(): a CanPort in the same
// process that the hub relays to and from directly (a frame it sends goes to every socket
// client, one from a socket client is queued for it; echoes as for any client), so the bus
// costs no socket hop and no extra thread. Its frames carry, as monotonic_stamp, the time the
// sender put them on the bus (the kernel's SO_TIMESTAMPNS of the record), not the time the
// owner got round to them: what a device on a real bus sees. local_port() and service() belong to the owner's
// thread; a hub with a local port must not be start()ed.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "hal/can/port/can_port.h"

namespace torquelab::can {

struct HubClientStats {
  uint64_t id = 0;  // 0, 1, 2 … in order of connection, never reused
  bool connected = true;
  uint64_t frames_received = 0;   // valid records this client sent to the hub
  uint64_t frames_delivered = 0;  // records queued to this client (copies and echoes)
  uint64_t frames_dropped = 0;    // other clients' frames lost: this client's queue was full
  uint64_t echoes_dropped = 0;    // own echoes lost: this client's queue was full
  uint64_t malformed = 0;         // records from this client that were not 16 bytes, or len > 8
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

  /// Descriptors to poll for POLLIN before service() (the listening socket and every client).
  void poll_fds(std::vector<int>& out) const;
  /// Accepts new clients (when `accept_new`: the listening socket was readable) and relays
  /// what every client sent; never blocks. Frames for a client are sent in one batch
  /// (sendmmsg) at the end, in order; so are the local port's: call flush() after sending on
  /// it.
  void service(bool accept_new = true);
  /// Sends what is queued for the socket clients (what the local port sent since).
  void flush();
  /// The in-process client (one per hub; the hub keeps ownership of its queue, the port
  /// must not outlive the hub). Queue: 4096 frames, the oldest dropped (counted) when full.
  std::unique_ptr<CanPort> local_port();

  const std::string& bus() const { return bus_; }
  std::size_t client_count() const;           // currently connected
  std::vector<HubClientStats> stats() const;  // every client seen, in connection order

 private:
  struct Client {
    int fd = -1;
    std::size_t stats_index = 0;
    std::vector<can_frame> out;  // queued for this client (copies and echoes, in order), sent by flush()
    std::vector<uint64_t> seq;   // each queued record's place in the hub's order (next_seq_)
  };
  // Sends client `to`'s queue from `from` to `to_end`; false: the rest was dropped or it left.
  bool send_queued(std::size_t to, std::size_t from, std::size_t to_end);
  void loop();
  void accept_clients();
  bool drain(std::size_t client);  // false: the client disconnected
  void forward(std::size_t from, const unsigned char* record, int64_t sent_ns);
  bool deliver(std::size_t to, const void* frame);  // false: the client's queue was full
  void disconnect(std::size_t client);
  void remove_disconnected();

  std::string bus_;
  int listen_fd_ = -1;
  int wake_fd_ = -1;  // eventfd: stop() wakes the loop
  std::thread thread_;
  std::vector<Client> clients_;  // loop thread only
  uint64_t next_seq_ = 0;        // order in which records were queued, across clients
  mutable std::mutex mutex_;     // guards stats_
  std::vector<HubClientStats> stats_;
  // The local client (local_port): its receive ring and settings.
  struct Local;
  std::unique_ptr<Local> local_;
  friend class LocalHubPort;
  void forward_local(const can_frame& frame);  // from the local client to the socket clients
};

}  // namespace torquelab::can
