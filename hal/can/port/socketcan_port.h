// SocketCanPort: CanPort on a kernel CAN interface (PF_CAN, SOCK_RAW, CAN_RAW), see
// docs/canopen.md §11. The kernel applies the filters, the error mask and the own-frame rule;
// own frames are recognised by MSG_CONFIRM. Frames are stamped with CLOCK_MONOTONIC in
// userspace after recvmsg (SO_TIMESTAMP would give the realtime clock).
//
// Needs a kernel with CAN (CONFIG_CAN, can-raw) and the interface up; on machines without it
// the constructor throws CanPortError (EAFNOSUPPORT) and the hub (hub.h, hub_port.h) stands in.
#pragma once

#include <string>
#include <vector>

#include "hal/can/port/can_port.h"

namespace torquelab::can {

class SocketCanPort final : public CanPort {
 public:
  // Open and bind `interface` (e.g. "can0", "vcan0"). Throws std::invalid_argument for a name
  // that cannot be an interface, CanPortError when the kernel refuses (no CAN support, no such
  // interface, interface down).
  explicit SocketCanPort(std::string interface);
  ~SocketCanPort() override;

  const std::string& name() const override { return interface_; }
  SendStatus send(const can_frame& frame) override;
  ReceiveStatus receive(ReceivedFrame& out) override;
  int fd() const override { return fd_; }
  void set_filters(const std::vector<can_filter>& filters, FilterMode mode) override;
  void set_error_mask(can_err_mask_t mask) override;
  void set_recv_own(bool on) override;

 private:
  void set_option(int option, const void* value, unsigned size, const char* what);

  std::string interface_;
  int fd_ = -1;
};

// Why an interface with these flags (SIOCGIFFLAGS) cannot carry frames, naming it ("can0 is
// down …" when IFF_UP is clear, "… not running …" when IFF_RUNNING is), with the command that
// fixes it; empty when both are set. The constructor throws CanPortError (ENETDOWN) with it.
std::string interface_down_problem(const std::string& interface, unsigned flags);

// The link kind of a network interface as `ip -details link show` prints it, read over
// rtnetlink (RTM_GETLINK, IFLA_LINKINFO / IFLA_INFO_KIND): "vcan" for a virtual CAN bus,
// "vxcan" for a virtual CAN tunnel, "can" for a controller driven through can-dev (every
// real adapter: on-chip, USB, PCI), "" for a link without a kind (a plain Ethernet card).
// Works without kernel CAN support (rtnetlink is always there). Throws CanPortError naming
// the interface: no such interface (ENODEV), or the netlink request failed.
std::string link_kind(const std::string& interface);

// True for the kinds with no wire behind them (vcan, vxcan): nothing real moves, so the
// emulated arm may run on them in lockstep (bus time).
bool is_virtual_can_kind(const std::string& kind);

}  // namespace torquelab::can
