#include "hal/timing.h"

#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>

namespace torquelab::hal {

int64_t monotonic_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

RealtimeSetup setup_realtime(int priority) {
  RealtimeSetup r;
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
    r.mlockall = true;
  } else {
    r.warnings.push_back(std::string("mlockall failed (") + std::strerror(errno) + "): page faults may delay cycles");
  }
  sched_param sp{};
  sp.sched_priority = priority;
  if (sched_setscheduler(0, SCHED_FIFO, &sp) == 0) {
    r.sched_fifo = true;
  } else {
    r.warnings.push_back(std::string("SCHED_FIFO ") + std::to_string(priority) + " refused (" + std::strerror(errno) +
                         "): running with the default scheduler");
  }
  if (prctl(PR_SET_TIMERSLACK, 1UL, 0, 0, 0) == 0) {
    r.timer_slack = true;
  } else {
    r.warnings.push_back(std::string("PR_SET_TIMERSLACK failed (") + std::strerror(errno) + ")");
  }
  return r;
}

Pacer::Pacer(int64_t period_ns) : period_(period_ns) {}

void Pacer::start() { next_ = monotonic_ns() + period_; }

Pacer::Wake Pacer::wait() {
  timespec ts{static_cast<time_t>(next_ / 1000000000), static_cast<long>(next_ % 1000000000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
  Wake w{next_, monotonic_ns(), false};
  w.overrun = w.wake_ns - w.deadline_ns > period_;
  next_ += period_;
  if (w.wake_ns >= next_) {  // whole slots passed: skip to the next grid point after now
    const int64_t behind = (w.wake_ns - next_) / period_ + 1;
    next_ += behind * period_;
    skipped_ += behind;
  }
  return w;
}

double Window::percentile(double p) {
  if (samples_.empty()) return 0;
  const size_t k = std::min(samples_.size() - 1, static_cast<size_t>(std::ceil(p * samples_.size())) - (p > 0 ? 1 : 0));
  std::nth_element(samples_.begin(), samples_.begin() + k, samples_.end());
  return samples_[k];
}

void Histogram::add(double us) {
  ++count_;
  max_ = std::max(max_, us);
  const int b = static_cast<int>(std::lround(std::max(0.0, us)));
  if (b < static_cast<int>(bins_.size())) {
    ++bins_[b];
  } else {
    ++overflow_;
  }
}

double Histogram::percentile(double p) const {
  if (count_ == 0) return 0;
  const int64_t rank = std::max<int64_t>(1, static_cast<int64_t>(std::ceil(p * count_)));
  int64_t seen = 0;
  for (size_t b = 0; b < bins_.size(); ++b) {
    seen += bins_[b];
    if (seen >= rank) return static_cast<double>(b);
  }
  return max_;
}

}  // namespace torquelab::hal
