#include "hal/hal_lcm.h"

#include <poll.h>

#include <stdexcept>

#include "lcmtypes/channels.h"
#include "lcmtypes/owner.h"

namespace torquelab::hal {

HalLcm::HalLcm(lcm::LCM& lcm, const std::string& prefix, Sink& sink, int64_t instance)
    : lcm_(lcm),
      sink_(sink),
      state_channel_(channels::joint_state(prefix)),
      ft_channel_(channels::ft(prefix)),
      status_channel_(channels::hal_status(prefix)) {
  if (!lcm_.good()) throw std::runtime_error("LCM could not be initialised (check --lcm-url / LCM_DEFAULT_URL)");
  command_sub_ = lcm_.subscribe(channels::joint_command(prefix), &HalLcm::on_command_raw, this);
  request_sub_ = lcm_.subscribe(channels::hal_request(prefix), &HalLcm::on_request_raw, this);
  // Requests and commands must not be lost in a burst; the loop drains every cycle anyway.
  command_sub_->setQueueCapacity(1000);
  request_sub_->setQueueCapacity(1000);
  status_sub_ = lcm_.subscribe(status_channel_, &HalLcm::on_status_raw, this);
  instance_ = instance;
}

HalLcm::~HalLcm() {
  lcm_.unsubscribe(command_sub_);
  lcm_.unsubscribe(request_sub_);
  lcm_.unsubscribe(status_sub_);
}

void HalLcm::on_status_raw(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
  if (owner::peek_instance<hal_status_t>(rbuf->data, rbuf->data_size) == instance_) return;  // our own
  auto m = channels::decode<hal_status_t>(rbuf->data, rbuf->data_size);
  if (!m) {
    ++malformed_request_;
    last_error_ = "malformed message on " + channel + " (" + std::to_string(rbuf->data_size) +
                  " bytes, not a torquelab.hal_status_t of this version) dropped";
    sink_.on_malformed(last_error_);
    return;
  }
  sink_.on_other_hal(*m);
}

void HalLcm::on_command_raw(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
  auto m = channels::decode<joint_command_t>(rbuf->data, rbuf->data_size);
  if (!m) {
    ++malformed_command_;
    last_error_ = "malformed message on " + channel + " (" + std::to_string(rbuf->data_size) + " bytes) dropped";
    sink_.on_malformed(last_error_);
    return;
  }
  sink_.on_command(*m);
}

void HalLcm::on_request_raw(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
  auto m = channels::decode<hal_request_t>(rbuf->data, rbuf->data_size);
  if (!m) {
    ++malformed_request_;
    last_error_ = "malformed message on " + channel + " (" + std::to_string(rbuf->data_size) + " bytes) dropped";
    sink_.on_malformed(last_error_);
    return;
  }
  sink_.on_request(*m);
}

int HalLcm::drain() {
  int n = 0;
  while (lcm_.handleTimeout(0) > 0) ++n;
  return n;
}

bool HalLcm::wait_fd(int64_t timeout_ns) {
  pollfd p{lcm_.getFileno(), POLLIN, 0};
  const timespec ts{static_cast<time_t>(timeout_ns / 1000000000), static_cast<long>(timeout_ns % 1000000000)};
  return ppoll(&p, 1, &ts, nullptr) > 0;
}

}  // namespace torquelab::hal
