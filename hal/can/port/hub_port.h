// HubPort: CanPort on a bus of the userspace CAN hub (hub.h), for machines without kernel CAN
// (docs/canopen.md §12). The read/write/poll code is the one used with PF_CAN; what the
// kernel does per socket is done here: the filter rule and error mask (filter.h), dropping
// the hub's own-frame echo unless recv-own is on. Frames are stamped with CLOCK_MONOTONIC.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "hal/can/port/can_port.h"

namespace torquelab::can {

class HubPort final : public CanPort {
 public:
  // Connect to the hub serving `bus`. Throws std::invalid_argument for a bad bus name,
  // CanPortError when no hub serves it (start torquelab-can-hub --bus <bus>).
  explicit HubPort(std::string bus);
  ~HubPort() override;

  const std::string& name() const override { return bus_; }
  SendStatus send(const can_frame& frame) override;
  ReceiveStatus receive(ReceivedFrame& out) override;
  int fd() const override { return fd_; }
  void set_filters(const std::vector<can_filter>& filters, FilterMode mode) override;
  void set_error_mask(can_err_mask_t mask) override { err_mask_ = mask; }
  void set_recv_own(bool on) override { recv_own_ = on; }

 private:
  std::string bus_;
  int fd_ = -1;
  std::vector<can_filter> filters_;
  FilterMode mode_ = FilterMode::any;
  can_err_mask_t err_mask_ = 0;
  bool recv_own_ = false;
  // Records read ahead by one recvmmsg (receive() hands them out one by one).
  struct Record {
    unsigned char bytes[CANFD_MTU + 1];  // one more than any valid record: oversize is seen
    unsigned len = 0;
    bool truncated = false;
  };
  static constexpr size_t kBatch = 64;
  std::array<Record, kBatch> batch_{};
  size_t batch_size_ = 0, batch_next_ = 0;
  bool refill(ReceiveStatus& status);
};

}  // namespace torquelab::can
