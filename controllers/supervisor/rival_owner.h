// The rival-owner rule: two supervisors on one prefix would both command the HAL under one lease
// (the HAL grants it to the same requester name, "torquelab-supervisor"). A supervisor that
// hears another's status (told apart from its own echo by the instance id, lcmtypes/owner.h)
// stops commanding and refuses ENABLE while the other is heard: for `window` seconds after its
// last status. Pure: time is an argument (seconds, any monotonic clock).
#pragma once

#include <cstdint>
#include <string>

namespace torquelab::supervisor {

class RivalOwner {
 public:
  explicit RivalOwner(double window = 1.0) : window_(window) {}
  /// Another supervisor's status, described as owner::describe() does, heard at `now`. True the
  /// first time one is heard.
  bool heard(std::string who, double now) {
    who_ = std::move(who);
    last_ = now;
    return count_++ == 0;
  }
  /// Heard within the window: ENABLE is refused.
  bool recent(double now) const { return count_ > 0 && now - last_ < window_; }
  int64_t count() const { return count_; }  // statuses heard in all
  const std::string& who() const { return who_; }

 private:
  double window_;
  int64_t count_ = 0;
  double last_ = 0;
  std::string who_;
};

}  // namespace torquelab::supervisor
