#include "hal/can/port/hub.h"

#include <linux/can.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>

#include "hal/can/port/can_port.h"
#include "hal/can/port/filter.h"
#include "hal/can/port/hub_protocol.h"

namespace torquelab::can {
namespace {

// Records read from one client per loop turn, so one chatty client cannot starve the others.
constexpr int kBurst = 64;

[[noreturn]] void throw_hub_error(const std::string& bus, const char* call, int e) {
  std::string text = "CAN hub bus '" + bus + "' at " + hub_protocol::printable_address(bus) + ": " + call +
                     " failed: " + std::strerror(e);
  if (e == EADDRINUSE) text += "; another hub already serves this bus: use it, stop it, or pick another bus name";
  throw CanPortError(bus, e, text);
}

}  // namespace

struct Hub::Local {
  static constexpr std::size_t kCapacity = 4096;
  std::vector<can_frame> ring = std::vector<can_frame>(kCapacity);
  std::vector<bool> own = std::vector<bool>(kCapacity);
  std::vector<int64_t> stamp = std::vector<int64_t>(kCapacity);  // monotonic ns it was sent, −1 unknown
  std::size_t head = 0, size = 0;
  uint64_t dropped = 0;
  bool recv_own = false;
  std::vector<can_filter> filters{can_filter{0, 0}};
  FilterMode mode = FilterMode::any;
  can_err_mask_t err_mask = 0;
  void push(const can_frame& f, bool is_own, int64_t sent_ns) {
    if (size == kCapacity) {  // drop the oldest, as a full socket queue drops the newest: counted
      head = (head + 1) % kCapacity;
      --size;
      ++dropped;
    }
    const std::size_t at = (head + size) % kCapacity;
    ring[at] = f;
    own[at] = is_own;
    stamp[at] = sent_ns;
    ++size;
  }
};

// The in-process client of a Hub serviced by its owner (hub.h).
class LocalHubPort final : public CanPort {
 public:
  explicit LocalHubPort(Hub& hub) : hub_(hub), local_(*hub.local_) {}
  const std::string& name() const override { return hub_.bus(); }
  SendStatus send(const can_frame& frame) override {
    if (frame.len > CAN_MAX_DLEN) return {SendResult::error, EINVAL, "send to hub"};  // as PF_CAN refuses it
    hub_.forward_local(frame);
    return {};
  }
  ReceiveStatus receive(ReceivedFrame& out) override {
    while (local_.size > 0) {
      out.frame = local_.ring[local_.head];
      out.own = local_.own[local_.head];
      const int64_t sent = local_.stamp[local_.head];
      local_.head = (local_.head + 1) % Hub::Local::kCapacity;
      --local_.size;
      if (out.own && !local_.recv_own) continue;
      out.frame.__pad = 0;
      if (!delivers(local_.filters, local_.mode, local_.err_mask, out.frame)) continue;
      // When the sender put it on the bus (the kernel's stamp), else now.
      out.monotonic_stamp = sent >= 0 ? std::chrono::nanoseconds(sent) : monotonic_now();
      return {ReceiveResult::frame, 0, ""};
    }
    return {ReceiveResult::empty, 0, ""};
  }
  int fd() const override { return hub_.listen_fd_; }  // poll Hub::poll_fds() instead
  void set_filters(const std::vector<can_filter>& filters, FilterMode mode) override {
    local_.filters = filters;
    local_.mode = mode;
  }
  void set_error_mask(can_err_mask_t mask) override { local_.err_mask = mask; }
  void set_recv_own(bool on) override { local_.recv_own = on; }

 private:
  Hub& hub_;
  Hub::Local& local_;
};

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

void Hub::poll_fds(std::vector<int>& out) const {
  out.push_back(listen_fd_);
  for (const Client& c : clients_)
    if (c.fd >= 0) out.push_back(c.fd);
}

void Hub::service(bool accept_new) {
  if (accept_new) accept_clients();
  {
    std::lock_guard lock(mutex_);
    for (std::size_t i = 0; i < clients_.size(); ++i) {
      if (clients_[i].fd < 0) continue;
      if (!drain(i)) disconnect(i);
    }
  }
  flush();
}

void Hub::flush() {
  std::lock_guard lock(mutex_);
  const std::size_t n = clients_.size();
  std::array<std::size_t, 16> pos_small{};
  std::vector<std::size_t> pos_large;
  std::size_t* pos = pos_small.data();
  if (n > pos_small.size()) {
    pos_large.assign(n, 0);
    pos = pos_large.data();
  }
  for (std::size_t to = 0; to < n; ++to)
    if (clients_[to].fd < 0) pos[to] = clients_[to].out.size();  // gone: nothing to send
  // Each pass sends, client by client, what may leave now: copies at once; an own echo only when
  // no other client still holds a record queued before it. The client holding the oldest unsent
  // record always moves on, so the passes end; with one sender per turn there are two.
  constexpr uint64_t kNone = UINT64_MAX;
  for (bool progress = true; progress;) {
    progress = false;
    for (std::size_t to = 0; to < n; ++to) {
      Client& c = clients_[to];
      const std::size_t start = pos[to], size = c.out.size();
      if (start == size) continue;
      uint64_t others_oldest = kNone;
      for (std::size_t k = 0; k < n; ++k)
        if (k != to && pos[k] < clients_[k].out.size())
          others_oldest = std::min(others_oldest, clients_[k].seq[pos[k]]);
      std::size_t end = start;
      while (end < size && !(c.out[end].__pad == hub_protocol::kOwnEchoMarker && c.seq[end] > others_oldest)) ++end;
      if (end == start) continue;
      pos[to] = send_queued(to, start, end) ? end : size;
      progress = true;
    }
  }
  for (Client& c : clients_) {
    c.out.clear();
    c.seq.clear();
  }
  remove_disconnected();
}

bool Hub::send_queued(std::size_t to, std::size_t from, std::size_t to_end) {
  Client& c = clients_[to];
  constexpr std::size_t kMax = 256;
  std::array<mmsghdr, kMax> msgs{};
  std::array<iovec, kMax> iov{};
  std::size_t done = from;
  while (done < to_end) {
    const std::size_t n = std::min(kMax, to_end - done);
    for (std::size_t k = 0; k < n; ++k) {
      iov[k] = {&c.out[done + k], CAN_MTU};
      msgs[k] = {};
      msgs[k].msg_hdr.msg_iov = &iov[k];
      msgs[k].msg_hdr.msg_iovlen = 1;
    }
    const int sent = ::sendmmsg(c.fd, msgs.data(), static_cast<unsigned>(n), MSG_DONTWAIT | MSG_NOSIGNAL);
    if (sent < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)
        stats_[c.stats_index].frames_dropped += c.out.size() - done;  // the client's queue is full
      else
        disconnect(to);  // EPIPE, ECONNRESET: gone; not a drop
      return false;
    }
    stats_[c.stats_index].frames_delivered += static_cast<uint64_t>(sent);
    done += static_cast<std::size_t>(sent);
    if (static_cast<std::size_t>(sent) < n) {  // the rest did not fit
      stats_[c.stats_index].frames_dropped += c.out.size() - done;
      return false;
    }
  }
  return true;
}

std::unique_ptr<CanPort> Hub::local_port() {
  if (!local_) local_ = std::make_unique<Local>();
  return std::make_unique<LocalHubPort>(*this);
}

void Hub::forward_local(const can_frame& f) {
  can_frame frame = f;
  frame.__pad = 0;
  std::lock_guard lock(mutex_);  // flush() sends it
  for (std::size_t to = 0; to < clients_.size(); ++to) {
    if (clients_[to].fd < 0) continue;
    if (!deliver(to, &frame)) ++stats_[clients_[to].stats_index].frames_dropped;
  }
  local_->push(frame, true, monotonic_now().count());  // the echo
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
    {
      std::lock_guard lock(mutex_);
      for (std::size_t i = 0; i < polled_clients; ++i) {
        if (fds[i + 2].revents == 0 || clients_[i].fd < 0) continue;
        if (!drain(i)) disconnect(i);
      }
    }
    flush();
  }
}

void Hub::accept_clients() {
  for (;;) {
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) return;  // EAGAIN: backlog empty; other errors: the client retries
    // The kernel stamps each record when the client sends it: the local port hands frames on
    // with the time they were put on the bus, not the time the hub got round to them.
    const int on = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on);
    std::lock_guard lock(mutex_);
    HubClientStats s;
    s.id = stats_.size();
    stats_.push_back(s);
    clients_.push_back({fd, stats_.size() - 1, {}, {}});
    clients_.back().out.reserve(256);
    clients_.back().seq.reserve(256);
  }
}

bool Hub::drain(std::size_t client) {
  // One byte more than CAN FD's MTU, so an oversized record is seen as such, not truncated to 16.
  struct Record {
    alignas(8) unsigned char bytes[CANFD_MTU + 1];
    alignas(cmsghdr) unsigned char control[CMSG_SPACE(sizeof(timespec))];
  };
  std::array<Record, kBurst> records;
  std::array<iovec, kBurst> iov;
  std::array<mmsghdr, kBurst> msgs{};
  for (int k = 0; k < kBurst; ++k) {
    iov[k] = {records[k].bytes, sizeof records[k].bytes};
    msgs[k].msg_hdr.msg_iov = &iov[k];
    msgs[k].msg_hdr.msg_iovlen = 1;
    msgs[k].msg_hdr.msg_control = records[k].control;
    msgs[k].msg_hdr.msg_controllen = sizeof records[k].control;
  }
  const int n = ::recvmmsg(clients_[client].fd, msgs.data(), kBurst, MSG_DONTWAIT, nullptr);
  if (n < 0) return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR;
  if (n == 0) return false;
  // SO_TIMESTAMPNS is CLOCK_REALTIME: to CLOCK_MONOTONIC with the offset of now.
  timespec rt{}, mono{};
  ::clock_gettime(CLOCK_REALTIME, &rt);
  ::clock_gettime(CLOCK_MONOTONIC, &mono);
  const int64_t offset = (int64_t{rt.tv_sec} - mono.tv_sec) * 1'000'000'000 + (rt.tv_nsec - mono.tv_nsec);
  for (int k = 0; k < n && clients_[client].fd >= 0; ++k) {
    const unsigned len = msgs[k].msg_len;
    if (len == 0) return false;  // end of connection
    // A classical frame is 16 bytes with len ≤ 8: the kernel refuses to send any other
    // (EINVAL), so a bus never carries one, and no port may hand one to a codec.
    if (len != CAN_MTU || (msgs[k].msg_hdr.msg_flags & MSG_TRUNC) ||
        reinterpret_cast<const can_frame*>(records[k].bytes)->len > CAN_MAX_DLEN) {
      ++stats_[clients_[client].stats_index].malformed;
      continue;
    }
    ++stats_[clients_[client].stats_index].frames_received;
    int64_t sent_ns = -1;
    for (cmsghdr* c = CMSG_FIRSTHDR(&msgs[k].msg_hdr); c; c = CMSG_NXTHDR(&msgs[k].msg_hdr, c))
      if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
        timespec ts;
        std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
        sent_ns = int64_t{ts.tv_sec} * 1'000'000'000 + ts.tv_nsec - offset;
      }
    forward(client, records[k].bytes, sent_ns);
  }
  return true;
}

void Hub::forward(std::size_t from, const unsigned char* record, int64_t sent_ns) {
  can_frame frame;
  std::memcpy(&frame, record, sizeof frame);
  frame.__pad = 0;  // a client cannot forge the echo marker for the others
  for (std::size_t to = 0; to < clients_.size(); ++to) {
    if (to == from || clients_[to].fd < 0) continue;
    if (!deliver(to, &frame)) ++stats_[clients_[to].stats_index].frames_dropped;
  }
  if (local_) local_->push(frame, false, sent_ns);
  frame.__pad = hub_protocol::kOwnEchoMarker;
  if (clients_[from].fd >= 0 && !deliver(from, &frame)) ++stats_[clients_[from].stats_index].echoes_dropped;
}

bool Hub::deliver(std::size_t to, const void* frame) {
  Client& c = clients_[to];
  if (c.out.size() >= 4096) return false;  // flush() has not run for long: the client's queue is full
  can_frame f;
  std::memcpy(&f, frame, sizeof f);
  c.out.push_back(f);
  c.seq.push_back(next_seq_++);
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
