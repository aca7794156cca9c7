#include "hal/can/port/socketcan_port.h"

#include <linux/can/raw.h>
#include <linux/if_link.h>
#include <linux/netlink.h>
#include <linux/rtnetlink.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace torquelab::can {
namespace {

// What to do about an errno at open time, for the exception message.
std::string advice(int error_number, const std::string& interface) {
  switch (error_number) {
    case EAFNOSUPPORT:
    case EPROTONOSUPPORT:
      return "this kernel has no SocketCAN support (CONFIG_CAN / can-raw module): the arm cannot be on "
             "this PC; to run the CAN path here on the emulated arm: torquelab up --backend can --emulate "
             "(hub buses instead of " +
             interface + ")";
    case ENODEV:
      return "no such network interface: check `ip link show`, bring up the adapter, or create a "
             "virtual bus (`ip link add dev vcan0 type vcan && ip link set up vcan0`); with no arm on "
             "this PC, run the emulated arm: torquelab up --backend can --emulate";
    case ENETDOWN: return "the interface is down: `ip link set " + interface + " up type can bitrate 1000000`";
    case EACCES:
    case EPERM: return "permission denied opening a raw CAN socket";
    default: return "see the errno text";
  }
}

[[noreturn]] void throw_open_error(const std::string& interface, const char* call, int error_number) {
  throw CanPortError(interface, error_number,
                     "CAN interface '" + interface + "': " + call + " failed: " + std::strerror(error_number) + "; " +
                         advice(error_number, interface));
}

}  // namespace

SocketCanPort::SocketCanPort(std::string interface) : interface_(std::move(interface)) {
  if (interface_.empty() || interface_.size() >= IFNAMSIZ)
    throw std::invalid_argument("CAN interface name '" + interface_ + "': expected 1 to " +
                                std::to_string(IFNAMSIZ - 1) + " characters");
  fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd_ < 0) throw_open_error(interface_, "socket(PF_CAN, SOCK_RAW, CAN_RAW)", errno);

  ifreq ifr{};
  std::memcpy(ifr.ifr_name, interface_.c_str(), interface_.size() + 1);
  if (::ioctl(fd_, SIOCGIFINDEX, &ifr) < 0) {
    const int e = errno;
    ::close(fd_);
    throw_open_error(interface_, "ioctl(SIOCGIFINDEX)", e);
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) < 0) {
    const int e = errno;
    ::close(fd_);
    throw_open_error(interface_, "bind", e);
  }
  // bind succeeds on a down interface, and the first write then consumes ENETDOWN: the
  // operator would read "bring-up did not finish". Check the flags now and say so.
  if (::ioctl(fd_, SIOCGIFFLAGS, &ifr) < 0) {
    const int e = errno;
    ::close(fd_);
    throw_open_error(interface_, "ioctl(SIOCGIFFLAGS)", e);
  }
  if (const std::string why = interface_down_problem(interface_, static_cast<unsigned>(ifr.ifr_flags)); !why.empty()) {
    ::close(fd_);
    fd_ = -1;
    throw CanPortError(interface_, ENETDOWN, why);
  }
}

std::string interface_down_problem(const std::string& interface, unsigned flags) {
  if (!(flags & IFF_UP))
    return interface + " is down (IFF_UP clear): bring it up: `ip link set " + interface +
           " type can bitrate 1000000 && ip link set " + interface + " up` (the bitrate of can.yaml)";
  if (!(flags & IFF_RUNNING))
    return interface +
           " is up but not running (IFF_RUNNING clear: no carrier — bus-off, or the adapter is unplugged): check the "
           "wiring and termination, then restart it: `ip link set " +
           interface + " down && ip link set " + interface + " up`";
  return {};
}

std::string link_kind(const std::string& interface) {
  const unsigned index = ::if_nametoindex(interface.c_str());
  if (index == 0) {
    const int e = errno;
    throw CanPortError(interface, e,
                       "interface '" + interface + "': " + std::strerror(e) + " (`ip link show` lists the interfaces)");
  }
  const int fd = ::socket(AF_NETLINK, SOCK_RAW | SOCK_CLOEXEC, NETLINK_ROUTE);
  if (fd < 0) {
    const int e = errno;
    throw CanPortError(interface, e, "interface '" + interface + "': socket(AF_NETLINK): " + std::strerror(e));
  }
  struct {
    nlmsghdr header;
    ifinfomsg info;
  } request{};
  request.header.nlmsg_len = sizeof request;
  request.header.nlmsg_type = RTM_GETLINK;
  request.header.nlmsg_flags = NLM_F_REQUEST;
  request.header.nlmsg_seq = 1;
  request.info.ifi_family = AF_UNSPEC;
  request.info.ifi_index = static_cast<int>(index);
  alignas(nlmsghdr) char reply[16384];
  ssize_t n = ::send(fd, &request, sizeof request, 0);
  if (n == static_cast<ssize_t>(sizeof request)) n = ::recv(fd, reply, sizeof reply, 0);
  const int e = errno;
  ::close(fd);
  if (n <= 0)
    throw CanPortError(interface, e, "interface '" + interface + "': RTM_GETLINK over netlink: " + std::strerror(e));
  int len = static_cast<int>(n);
  for (auto* h = reinterpret_cast<nlmsghdr*>(reply); NLMSG_OK(h, len); h = NLMSG_NEXT(h, len)) {
    if (h->nlmsg_type == NLMSG_ERROR) {
      const int err = -reinterpret_cast<const nlmsgerr*>(NLMSG_DATA(h))->error;
      throw CanPortError(interface, err, "interface '" + interface + "': RTM_GETLINK: " + std::strerror(err));
    }
    if (h->nlmsg_type != RTM_NEWLINK) continue;
    auto* info = static_cast<ifinfomsg*>(NLMSG_DATA(h));
    int attrs_len = static_cast<int>(IFLA_PAYLOAD(h));
    for (auto* a = IFLA_RTA(info); RTA_OK(a, attrs_len); a = RTA_NEXT(a, attrs_len)) {
      if (a->rta_type != IFLA_LINKINFO) continue;
      int nested_len = static_cast<int>(RTA_PAYLOAD(a));
      for (auto* k = static_cast<rtattr*>(RTA_DATA(a)); RTA_OK(k, nested_len); k = RTA_NEXT(k, nested_len))
        if (k->rta_type == IFLA_INFO_KIND)
          return std::string(static_cast<const char*>(RTA_DATA(k)),
                             ::strnlen(static_cast<const char*>(RTA_DATA(k)), RTA_PAYLOAD(k)));
    }
    return {};  // a link without IFLA_LINKINFO: no kind
  }
  throw CanPortError(interface, EPROTO, "interface '" + interface + "': RTM_GETLINK gave no RTM_NEWLINK reply");
}

bool is_virtual_can_kind(const std::string& kind) { return kind == "vcan" || kind == "vxcan"; }

SocketCanPort::~SocketCanPort() {
  if (fd_ >= 0) ::close(fd_);
}

SendStatus SocketCanPort::send(const can_frame& frame) {
  const ssize_t n = ::write(fd_, &frame, sizeof frame);
  if (n == static_cast<ssize_t>(sizeof frame)) return {};
  if (n >= 0) return {SendResult::error, 0, "short write of a CAN frame"};
  const int e = errno;
  // ENOBUFS: qdisc/driver queue full (§11). EAGAIN: socket send buffer full. Both: not sent.
  if (e == ENOBUFS || e == EAGAIN) return {SendResult::tx_queue_full, e, "write"};
  return {SendResult::error, e, "write"};
}

ReceiveStatus SocketCanPort::receive(ReceivedFrame& out) {
  iovec iov{&out.frame, sizeof out.frame};
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
  if (n < 0) {
    const int e = errno;
    if (e == EAGAIN || e == EWOULDBLOCK) return {ReceiveResult::empty, 0, ""};
    return {ReceiveResult::error, e, "recvmsg"};
  }
  if (n != static_cast<ssize_t>(sizeof out.frame) || (msg.msg_flags & MSG_TRUNC))
    return {ReceiveResult::error, 0, "recvmsg returned a record that is not a 16-byte can_frame"};
  out.monotonic_stamp = monotonic_now();
  out.own = (msg.msg_flags & MSG_CONFIRM) != 0;
  return {ReceiveResult::frame, 0, ""};
}

void SocketCanPort::set_option(int option, const void* value, unsigned size, const char* what) {
  if (::setsockopt(fd_, SOL_CAN_RAW, option, value, size) < 0) {
    const int e = errno;
    throw CanPortError(interface_, e,
                       "CAN interface '" + interface_ + "': setsockopt(" + what + ") failed: " + std::strerror(e));
  }
}

void SocketCanPort::set_filters(const std::vector<can_filter>& filters, FilterMode mode) {
  if (filters.size() > CAN_RAW_FILTER_MAX)
    throw std::invalid_argument("CAN interface '" + interface_ + "': " + std::to_string(filters.size()) +
                                " filters, at most " + std::to_string(CAN_RAW_FILTER_MAX));
  const int join = mode == FilterMode::join ? 1 : 0;
  set_option(CAN_RAW_JOIN_FILTERS, &join, sizeof join, "CAN_RAW_JOIN_FILTERS");
  // (nullptr, 0) removes every filter: the socket receives no data frames.
  set_option(CAN_RAW_FILTER, filters.empty() ? nullptr : filters.data(),
             static_cast<unsigned>(filters.size() * sizeof(can_filter)), "CAN_RAW_FILTER");
}

void SocketCanPort::set_error_mask(can_err_mask_t mask) {
  set_option(CAN_RAW_ERR_FILTER, &mask, sizeof mask, "CAN_RAW_ERR_FILTER");
}

void SocketCanPort::set_recv_own(bool on) {
  const int value = on ? 1 : 0;
  set_option(CAN_RAW_RECV_OWN_MSGS, &value, sizeof value, "CAN_RAW_RECV_OWN_MSGS");
}

}  // namespace torquelab::can
