// The wire convention between the userspace CAN hub (hub.h) and its clients (hub_port.h),
// docs/canopen.md §12. Given one home so both sides read the same constants.
//
//   Transport  AF_UNIX SOCK_SEQPACKET, abstract address "\0torquelab-<bus>" (no file, gone
//              when the hub exits). One record = one raw 16-byte struct can_frame, host order.
//   Delivery   the hub copies every record from a client to every other client of the bus
//              with __pad = 0, and echoes it to the sender with __pad = kOwnEchoMarker; the
//              client drops the echo unless recv-own is on, and then reports it as own with
//              __pad zeroed. Records of any other size, or with len > 8, are discarded and
//              counted by the hub (HubPort refuses to send the latter, as SocketCAN does).
//   Back-pressure  the hub never blocks: a record for a client whose queue is full is dropped
//              and counted for that client. A client whose own queue to the hub is full gets
//              EAGAIN, which the port reports as tx_queue_full (the kernel's ENOBUFS).
#pragma once

#include <sys/socket.h>
#include <sys/un.h>

#include <cstdint>
#include <string>

namespace torquelab::can::hub_protocol {

inline constexpr uint8_t kOwnEchoMarker = 1;  // in can_frame::__pad of the sender's echo
inline constexpr std::size_t kMaxBusName = 64;

// Throws std::invalid_argument unless `bus` is 1..kMaxBusName characters of [A-Za-z0-9_.-].
void check_bus_name(const std::string& bus);

// The abstract socket address of `bus` and its length for bind()/connect().
struct Address {
  sockaddr_un addr{};
  socklen_t length = 0;
};
Address address_of(const std::string& bus);

// Human-readable form of the address, "@torquelab-<bus>" (as `ss -x` prints it).
std::string printable_address(const std::string& bus);

}  // namespace torquelab::can::hub_protocol
