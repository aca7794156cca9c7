#include "hal/can/port/hub_port.h"

#include <linux/can/raw.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include "hal/can/port/filter.h"
#include "hal/can/port/hub_protocol.h"

namespace torquelab::can {

HubPort::HubPort(std::string bus) : bus_(std::move(bus)), filters_(default_filters()) {
  const hub_protocol::Address address = hub_protocol::address_of(bus_);
  fd_ = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) {
    const int e = errno;
    throw CanPortError(bus_, e,
                       "CAN hub bus '" + bus_ + "': socket(AF_UNIX, SOCK_SEQPACKET) failed: " + std::strerror(e));
  }
  // A non-blocking AF_UNIX connect completes at once or fails; EAGAIN means the hub's accept
  // backlog is full (the hub is stuck), which must not hang the caller.
  if (::connect(fd_, reinterpret_cast<const sockaddr*>(&address.addr), address.length) < 0) {
    const int e = errno;
    ::close(fd_);
    std::string text = "CAN hub bus '" + bus_ + "': cannot connect to " + hub_protocol::printable_address(bus_) + ": " +
                       std::strerror(e);
    if (e == EAGAIN)
      text += "; the hub is not accepting connections (backlog full): restart it";
    else
      text += "; no hub serves this bus: start `torquelab-can-hub --bus " + bus_ +
              "` (or a torquelab::can::Hub in the process), or use SocketCAN where the kernel has CAN";
    throw CanPortError(bus_, e, text);
  }
}

HubPort::~HubPort() {
  if (fd_ >= 0) ::close(fd_);
}

SendStatus HubPort::send(const can_frame& frame) {
  if (frame.len > CAN_MAX_DLEN) return {SendResult::error, EINVAL, "send to hub"};  // as PF_CAN refuses it
  const ssize_t n = ::send(fd_, &frame, sizeof frame, MSG_DONTWAIT | MSG_NOSIGNAL);
  if (n == static_cast<ssize_t>(sizeof frame)) return {};
  if (n >= 0) return {SendResult::error, 0, "short send of a CAN frame to the hub"};
  const int e = errno;
  // The hub is not draining this client: the stand-in for the kernel's ENOBUFS (§12).
  if (e == EAGAIN || e == EWOULDBLOCK || e == ENOBUFS) return {SendResult::tx_queue_full, e, "send to hub"};
  return {SendResult::error, e, "send to hub"};
}

bool HubPort::refill(ReceiveStatus& status) {
  // One recvmmsg takes everything queued (up to kBatch records): one system call per cycle
  // instead of one per frame.
  std::array<mmsghdr, kBatch> msgs{};
  std::array<iovec, kBatch> iov{};
  for (size_t k = 0; k < kBatch; ++k) {
    iov[k] = {&batch_[k].bytes, sizeof batch_[k].bytes};
    msgs[k].msg_hdr.msg_iov = &iov[k];
    msgs[k].msg_hdr.msg_iovlen = 1;
  }
  const int n = ::recvmmsg(fd_, msgs.data(), kBatch, MSG_DONTWAIT, nullptr);
  if (n < 0) {
    const int e = errno;
    status = (e == EAGAIN || e == EWOULDBLOCK) ? ReceiveStatus{ReceiveResult::empty, 0, ""}
                                               : ReceiveStatus{ReceiveResult::error, e, "recvmmsg from hub"};
    return false;
  }
  if (n == 0) {
    status = {ReceiveResult::error, 0, "the hub closed the connection"};
    return false;
  }
  for (int k = 0; k < n; ++k) {
    batch_[k].len = msgs[k].msg_len;
    batch_[k].truncated = (msgs[k].msg_hdr.msg_flags & MSG_TRUNC) != 0;
  }
  batch_size_ = static_cast<size_t>(n);
  batch_next_ = 0;
  return true;
}

ReceiveStatus HubPort::receive(ReceivedFrame& out) {
  for (;;) {
    if (batch_next_ == batch_size_) {
      ReceiveStatus st;
      if (!refill(st)) return st;
    }
    const Record& r = batch_[batch_next_++];
    if (r.len == 0) return {ReceiveResult::error, 0, "the hub closed the connection"};
    if (r.len != sizeof out.frame || r.truncated)
      return {ReceiveResult::error, 0, "the hub sent a record that is not a 16-byte can_frame"};
    std::memcpy(&out.frame, r.bytes, sizeof out.frame);
    const bool own = out.frame.__pad == hub_protocol::kOwnEchoMarker;
    if (own && !recv_own_) continue;
    out.frame.__pad = 0;
    // The kernel applies the filters to own frames too.
    if (!delivers(filters_, mode_, err_mask_, out.frame)) continue;
    out.monotonic_stamp = monotonic_now();
    out.own = own;
    return {ReceiveResult::frame, 0, ""};
  }
}

void HubPort::set_filters(const std::vector<can_filter>& filters, FilterMode mode) {
  if (filters.size() > CAN_RAW_FILTER_MAX)
    throw std::invalid_argument("CAN hub bus '" + bus_ + "': " + std::to_string(filters.size()) + " filters, at most " +
                                std::to_string(CAN_RAW_FILTER_MAX));
  filters_ = filters;
  mode_ = mode;
}

}  // namespace torquelab::can
