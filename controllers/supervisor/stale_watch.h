// Stale-state detection: no joint state from the HAL for longer than a timeout means the HAL is
// gone or frozen; the supervisor stops commanding and says so, and ENABLE is refused until states
// arrive again. Pure: the age of the newest state is an argument.
#pragma once

namespace torquelab::supervisor {

class StaleWatch {
 public:
  enum class Change { kNone, kBecameStale, kFresh };
  explicit StaleWatch(double timeout) : timeout_(timeout) {}
  /// `age`: seconds since the newest joint state arrived (call only once one has).
  Change check(double age) {
    if (age > timeout_ && !stale_) {
      stale_ = true;
      return Change::kBecameStale;
    }
    if (age <= timeout_ && stale_) {
      stale_ = false;
      return Change::kFresh;
    }
    return Change::kNone;
  }
  bool stale() const { return stale_; }

 private:
  double timeout_;
  bool stale_ = false;
};

}  // namespace torquelab::supervisor
