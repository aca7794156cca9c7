#include "hal/can/port/hub.h"

#include <linux/can.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "hal/can/port/can_port.h"
#include "hal/can/port/hub_protocol.h"

namespace torquelab::can {
namespace {

// Records read from one client per loop turn, so one chatty client cannot starve the others.
constexpr int kBurst = 64;

[[noreturn]] void throw_hub_error(const std::string& bus, const char* call, int e) {
  std::string text = "CAN hub bus '" + bus + "' at " + hub_protocol::printable_address(bus) + ": " +
                     call + " failed: " + std::strerror(e);
  if (e == EADDRINUSE) text += "; another hub already serves this bus: use it, stop it, or pick another bus name";
  throw CanPortError(bus, e, text);
}

}  // namespace

Hub::Hub(std::string bus) : bus_(std::move(bus)) {
  const hub_protocol::Address address = hub_protocol::address_of(bus_);
  listen_fd_ = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (listen_fd_ < 0) throw_hub_error(bus_, "socket(AF_UNIX, SOCK_SEQPACKET)", errno);
  if (::bind(listen_fd_, reinterpret_cast<const sockaddr*>(&address.addr), address.length) < 0 ||
      ::listen(listen_fd_, 64) < 0) {
    const int e = errno;
    ::close(listen_fd_);
    throw_hub_error(bus_, "bind/listen", e);
  }
  wake_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (wake_fd_ < 0) {
    const int e = errno;
    ::close(listen_fd_);
    throw_hub_error(bus_, "eventfd", e);
  }
}

Hub::~Hub() {
  stop();
  for (const Client& c : clients_)
    if (c.fd >= 0) ::close(c.fd);
  ::close(listen_fd_);
  ::close(wake_fd_);
}

void Hub::start() {
  if (thread_.joinable()) return;
  uint64_t pending = 0;
  [[maybe_unused]] const ssize_t n = ::read(wake_fd_, &pending, sizeof pending);  // clear an old stop
  thread_ = std::thread([this] { loop(); });
}

void Hub::stop() {
  if (!thread_.joinable()) return;
  const uint64_t one = 1;
  [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof one);
  thread_.join();
}

std::size_t Hub::client_count() const {
  std::lock_guard lock(mutex_);
  return static_cast<std::size_t>(
      std::count_if(stats_.begin(), stats_.end(), [](const HubClientStats& s) { return s.connected; }));
}

std::vector<HubClientStats> Hub::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

void Hub::loop() {
  std::vector<pollfd> fds;
  for (;;) {
    fds.clear();
    fds.push_back({wake_fd_, POLLIN, 0});
    fds.push_back({listen_fd_, POLLIN, 0});
    for (const Client& c : clients_) fds.push_back({c.fd, POLLIN, 0});
    if (::poll(fds.data(), fds.size(), -1) < 0) {
      if (errno == EINTR) continue;
      return;  // EFAULT/EINVAL/ENOMEM: nothing sensible left to do; ports see the hub vanish
    }
    if (fds[0].revents) return;
    const std::size_t polled_clients = fds.size() - 2;  // accept below appends to clients_
    if (fds[1].revents & POLLIN) accept_clients();
    for (std::size_t i = 0; i < polled_clients; ++i) {
      if (fds[i + 2].revents == 0 || clients_[i].fd < 0) continue;
      std::lock_guard lock(mutex_);
      if (!drain(i)) disconnect(i);
    }
    remove_disconnected();
  }
}

void Hub::accept_clients() {
  for (;;) {
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) return;  // EAGAIN: backlog empty; other errors: the client retries
    std::lock_guard lock(mutex_);
    HubClientStats s;
    s.id = stats_.size();
    stats_.push_back(s);
    clients_.push_back({fd, stats_.size() - 1});
  }
}

bool Hub::drain(std::size_t client) {
  // One byte more than CAN FD's MTU, so an oversized record is seen as such, not truncated to 16.
  alignas(8) unsigned char record[CANFD_MTU + 1];
  for (int k = 0; k < kBurst && clients_[client].fd >= 0; ++k) {
    const ssize_t n = ::recv(clients_[client].fd, record, sizeof record, MSG_DONTWAIT);
    if (n < 0) return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR;
    if (n == 0) return false;  // end of connection
    // A classical frame is 16 bytes with len ≤ 8: the kernel refuses to send any other
    // (EINVAL), so a bus never carries one, and no port may hand one to a codec.
    if (n != static_cast<ssize_t>(CAN_MTU) || reinterpret_cast<const can_frame*>(record)->len > CAN_MAX_DLEN) {
      ++stats_[clients_[client].stats_index].malformed;
      continue;
    }
    ++stats_[clients_[client].stats_index].frames_received;
    forward(client, record);
  }
  return true;
}

void Hub::forward(std::size_t from, const unsigned char* record) {
  can_frame frame;
  std::memcpy(&frame, record, sizeof frame);
  frame.__pad = 0;  // a client cannot forge the echo marker for the others
  for (std::size_t to = 0; to < clients_.size(); ++to) {
    if (to == from || clients_[to].fd < 0) continue;
    if (!deliver(to, &frame)) ++stats_[clients_[to].stats_index].frames_dropped;
  }
  frame.__pad = hub_protocol::kOwnEchoMarker;
  if (clients_[from].fd >= 0 && !deliver(from, &frame)) ++stats_[clients_[from].stats_index].echoes_dropped;
}

bool Hub::deliver(std::size_t to, const void* frame) {
  const ssize_t n = ::send(clients_[to].fd, frame, CAN_MTU, MSG_DONTWAIT | MSG_NOSIGNAL);
  if (n == static_cast<ssize_t>(CAN_MTU)) {
    ++stats_[clients_[to].stats_index].frames_delivered;
    return true;
  }
  if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) return false;
  disconnect(to);  // EPIPE, ECONNRESET: the client is gone; not a drop
  return true;
}

void Hub::disconnect(std::size_t client) {
  if (clients_[client].fd < 0) return;
  ::close(clients_[client].fd);
  clients_[client].fd = -1;
  stats_[clients_[client].stats_index].connected = false;
}

void Hub::remove_disconnected() {
  std::erase_if(clients_, [](const Client& c) { return c.fd < 0; });
}

}  // namespace torquelab::can
