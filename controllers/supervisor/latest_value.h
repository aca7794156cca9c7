// LatestValue<T>: hands the newest of a stream of values from one writer thread to one reader
// thread (a triple buffer). Both sides are wait-free and lock-free and never copy under the
// other's feet: of the three slots, the writer owns one (back), the reader owns one (front), and
// the third (middle) is in transit; publish() and take() swap a slot with the middle in one
// atomic exchange. A value published while the reader holds an older one waits in the middle;
// values the reader never takes are overwritten (only the newest matters).
//
// Threads: exactly one writer (back(), publish()) and one reader (take()). Real-time safe:
// no allocation, no lock, no loop.
#pragma once

#include <array>
#include <atomic>

namespace torquelab::supervisor {

template <class T>
class LatestValue {
 public:
  /// Writer: the slot to fill; the reader cannot see it until publish().
  T& back() { return slots_[back_]; }
  /// Writer: makes back() the newest value; back() is then another slot (holding stale data).
  void publish() { back_ = middle_.exchange(back_ | kFresh, std::memory_order_acq_rel) & kIndex; }

  /// Reader: the newest value published since the previous take(), or nullptr if none. The
  /// pointee stays valid and unchanged until the next take().
  const T* take() {
    if (!(middle_.load(std::memory_order_relaxed) & kFresh)) return nullptr;
    front_ = middle_.exchange(front_, std::memory_order_acq_rel) & kIndex;
    return &slots_[front_];
  }

 private:
  static constexpr int kIndex = 3, kFresh = 4;  // middle_ = slot index | kFresh when unread
  std::array<T, 3> slots_{};
  int back_ = 0;   // writer only
  int front_ = 1;  // reader only
  std::atomic<int> middle_{2};
};

}  // namespace torquelab::supervisor
