// Lock-free sample window: one real-time writer (push), one reader that summarises the
// samples pushed since its previous call (p50/p99/max). push() allocates nothing.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdint>
#include <vector>

namespace torquelab::supervisor {

struct Summary {
  double p50 = 0, p99 = 0, max = 0;
  int64_t count = 0;
};

/// Percentile of sorted-in-place `v` (nearest rank); 0 when empty.
inline double percentile(std::vector<double>& v, double p) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

inline Summary summarize(std::vector<double> v) {
  Summary s;
  s.count = static_cast<int64_t>(v.size());
  if (v.empty()) return s;
  s.max = *std::max_element(v.begin(), v.end());
  s.p99 = percentile(v, 0.99);
  s.p50 = percentile(v, 0.50);
  return s;
}

class SampleWindow {
 public:
  static constexpr size_t kCapacity = 4096;  // > 4 s at 1 kHz
  void push(double v) {
    const uint64_t i = head_.load(std::memory_order_relaxed);
    buf_[i % kCapacity].store(static_cast<float>(v), std::memory_order_relaxed);
    head_.store(i + 1, std::memory_order_release);
  }
  /// Samples since the previous call (the newest kCapacity at most). Reader thread only.
  Summary take() {
    const uint64_t head = head_.load(std::memory_order_acquire);
    uint64_t from = std::max(read_, head > kCapacity ? head - kCapacity : 0);
    std::vector<double> v;
    v.reserve(head - from);
    for (uint64_t i = from; i < head; ++i) v.push_back(buf_[i % kCapacity].load(std::memory_order_relaxed));
    read_ = head;
    return summarize(std::move(v));
  }

 private:
  std::array<std::atomic<float>, kCapacity> buf_{};
  std::atomic<uint64_t> head_{0};
  uint64_t read_ = 0;
};

}  // namespace torquelab::supervisor
