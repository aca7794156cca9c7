// Cycle pacing and timing statistics for the HAL loop (docs/architecture.md §3 "Pacing").
//
// Pacer: absolute deadlines on CLOCK_MONOTONIC, t_k = t_0 + k·period, slept to with
// clock_nanosleep(TIMER_ABSTIME). A cycle that wakes more than one period after its deadline
// is an overrun; the schedule is never shifted by it: the next deadline is the next grid
// point after "now" (missed slots are skipped, not run back to back), so one late cycle
// costs at most the slots it covered and the grid stays t_0 + k·period.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace torquelab::hal {

/// Monotonic clock in ns / s.
int64_t monotonic_ns();
inline double monotonic_s() { return static_cast<double>(monotonic_ns()) * 1e-9; }

/// What real-time setup achieved: each step is tried, a failure is reported, not fatal.
struct RealtimeSetup {
  bool mlockall = false, sched_fifo = false, timer_slack = false;
  std::vector<std::string> warnings;  // one line per step that failed and why
};
/// mlockall(MCL_CURRENT|MCL_FUTURE), SCHED_FIFO at `priority` for the calling thread,
/// PR_SET_TIMERSLACK 1 ns.
RealtimeSetup setup_realtime(int priority = 80);

class Pacer {
 public:
  explicit Pacer(int64_t period_ns);
  /// First deadline = now + one period.
  void start();
  struct Wake {
    int64_t deadline_ns;  // the deadline this cycle was scheduled for
    int64_t wake_ns;      // when it actually started
    bool overrun;         // wake − deadline > period
  };
  /// Sleeps to the next deadline (returns at once when it already passed).
  Wake wait();
  int64_t period_ns() const { return period_; }
  int64_t next_deadline_ns() const { return next_; }
  int64_t skipped_slots() const { return skipped_; }

 private:
  int64_t period_;
  int64_t next_ = 0;
  int64_t skipped_ = 0;
};

/// Samples (µs) over a window, preallocated; percentiles on demand (nearest rank).
class Window {
 public:
  explicit Window(size_t capacity) { samples_.reserve(capacity); }
  void add(double v) {
    if (samples_.size() < samples_.capacity()) samples_.push_back(v);
    if (v > max_) max_ = v;
  }
  bool empty() const { return samples_.empty(); }
  size_t size() const { return samples_.size(); }
  double max() const { return max_; }
  /// p in [0, 1]; reorders the samples. 0 when empty.
  double percentile(double p);
  void clear() {
    samples_.clear();
    max_ = 0;
  }

 private:
  std::vector<double> samples_;
  double max_ = 0;
};

/// Whole-run histogram in 1 µs bins up to `max_us` (beyond: overflow, max kept exactly).
class Histogram {
 public:
  explicit Histogram(int max_us = 20000) : bins_(max_us + 1, 0) {}
  void add(double us);
  int64_t count() const { return count_; }
  double max() const { return max_; }
  double percentile(double p) const;  // µs, bin resolution

 private:
  std::vector<int64_t> bins_;
  int64_t count_ = 0, overflow_ = 0;
  double max_ = 0;
};

}  // namespace torquelab::hal
