#include "hal/can/port/can_port.h"

#include <poll.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <utility>

namespace torquelab::can {
namespace {

std::string describe(const char* operation, int error_number) {
  std::string text = operation;
  if (error_number != 0) {
    text += ": ";
    text += std::strerror(error_number);
  }
  return text;
}

}  // namespace

std::string SendStatus::message() const {
  switch (result) {
    case SendResult::ok: return "ok";
    case SendResult::tx_queue_full: return "tx queue full (" + describe(operation, error_number) + ")";
    case SendResult::error: break;
  }
  return describe(operation, error_number);
}

std::string ReceiveStatus::message() const {
  switch (result) {
    case ReceiveResult::frame: return "frame";
    case ReceiveResult::empty: return "empty";
    case ReceiveResult::error: break;
  }
  return describe(operation, error_number);
}

CanPortError::CanPortError(std::string port, int error_number, const std::string& message)
    : std::runtime_error(message), port_(std::move(port)), error_number_(error_number) {}

std::chrono::nanoseconds monotonic_now() {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return std::chrono::seconds(ts.tv_sec) + std::chrono::nanoseconds(ts.tv_nsec);
}

int wait_readable(pollfd* fds, std::size_t count, std::chrono::nanoseconds timeout) {
  const int64_t ns = std::max<int64_t>(0, timeout.count());
  const timespec ts{static_cast<time_t>(ns / 1'000'000'000), static_cast<long>(ns % 1'000'000'000)};
  const int r = ::ppoll(fds, count, &ts, nullptr);
  return r < 0 && errno == EINTR ? 0 : r;
}

}  // namespace torquelab::can
