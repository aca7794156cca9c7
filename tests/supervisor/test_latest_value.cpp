// LatestValue (controllers/supervisor/latest_value.h): the reader gets the newest published
// value, once, and never a value the writer is still filling — checked single-threaded for the
// hand-over rules and with two threads for tearing (run under TSan by scripts/test-sanitizers).
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <thread>

#include "controllers/supervisor/latest_value.h"

namespace torquelab::supervisor {
namespace {

TEST(LatestValue, ReaderGetsTheNewestValueOnceAndNothingBeforeAPublish) {
  LatestValue<int> v;
  EXPECT_EQ(v.take(), nullptr);
  v.back() = 1;
  v.publish();
  v.back() = 2;
  v.publish();  // 1 was never taken: overwritten
  const int* got = v.take();
  ASSERT_NE(got, nullptr);
  EXPECT_EQ(*got, 2);
  EXPECT_EQ(v.take(), nullptr) << "taken once";
  v.back() = 3;
  v.publish();
  v.back() = 4;  // filled, not published: invisible
  got = v.take();
  ASSERT_NE(got, nullptr);
  EXPECT_EQ(*got, 3);
}

TEST(LatestValue, TheTakenValueStaysUnchangedWhileTheWriterGoesOn) {
  LatestValue<int> v;
  v.back() = 10;
  v.publish();
  const int* held = v.take();
  for (int i = 11; i < 20; ++i) {  // the writer cycles through the other two slots only
    v.back() = i;
    v.publish();
  }
  EXPECT_EQ(*held, 10);
  EXPECT_EQ(*v.take(), 19);
}

// A writer thread publishes blocks whose every word is its sequence number while the reader
// takes: each value taken is whole (one sequence number throughout) and newer than the last.
TEST(LatestValue, TwoThreadsNeverSeeATornValue) {
  struct Block {
    std::array<int64_t, 32> words{};
  };
  LatestValue<Block> v;
  constexpr int64_t kValues = 200000;
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (int64_t k = 1; k <= kValues; ++k) {
      v.back().words.fill(k);
      v.publish();
    }
    done = true;
  });
  int64_t last = 0, taken = 0;
  auto check = [&](const Block* b) {
    if (!b) return;
    const int64_t k = b->words[0];
    for (int64_t w : b->words) ASSERT_EQ(w, k) << "torn value";
    ASSERT_GT(k, last);
    last = k;
    ++taken;
  };
  while (!done) check(v.take());
  writer.join();
  check(v.take());
  EXPECT_EQ(last, kValues) << "the newest value arrives";
  EXPECT_GT(taken, 0);
}

}  // namespace
}  // namespace torquelab::supervisor
