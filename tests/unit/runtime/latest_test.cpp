// Latest<T>: the single-writer sequence-lock slot that hands samples from a middleware thread to
// the loop. Empty, store/load, version, and a writer/reader torture test for torn reads.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <thread>

#include "exo/runtime/latest.hpp"

namespace exo::rt {
namespace {

struct Sample {
  uint64_t a;
  double b;
  int32_t c;
  float d;
};

TEST(latest, EmptySlotLoadsNothingAndLeavesOutputUntouched) {
  Latest<Sample> slot;
  Sample out{7, 7.5, 7, 7.5f};
  EXPECT_FALSE(slot.load(out));
  EXPECT_EQ(out.a, 7u);
  EXPECT_EQ(out.b, 7.5);
  EXPECT_EQ(slot.version(), 0u);
}

TEST(latest, LoadReturnsTheLastStoredValue) {
  Latest<Sample> slot;
  slot.store({1, 1.25, -1, 0.5f});
  Sample out{};
  ASSERT_TRUE(slot.load(out));
  EXPECT_EQ(out.a, 1u);
  EXPECT_EQ(out.b, 1.25);
  EXPECT_EQ(out.c, -1);
  EXPECT_EQ(out.d, 0.5f);
  slot.store({2, 2.5, -2, 1.5f});
  ASSERT_TRUE(slot.load(out));
  EXPECT_EQ(out.a, 2u);
  EXPECT_EQ(out.b, 2.5);
  EXPECT_EQ(out.c, -2);
  EXPECT_EQ(out.d, 1.5f);
  // Loading does not consume.
  Sample again{};
  ASSERT_TRUE(slot.load(again));
  EXPECT_EQ(again.a, 2u);
}

TEST(latest, VersionCountsStores) {
  Latest<uint64_t> slot;
  EXPECT_EQ(slot.version(), 0u);
  for (uint64_t i = 1; i <= 37; ++i) {
    slot.store(i * 3);
    EXPECT_EQ(slot.version(), i);
  }
  uint64_t out = 0;
  ASSERT_TRUE(slot.load(out));
  EXPECT_EQ(out, 111u);
  EXPECT_EQ(slot.version(), 37u);  // loads do not count
}

// Every field equals the writer's counter: a torn read shows up as unequal fields.
struct Wide {
  uint64_t v[24];
};

TEST(latest, ConcurrentReaderNeverSeesATornOrOlderValue) {
  Latest<Wide> slot;
  std::atomic<bool> stop{false};
  std::atomic<uint64_t> stored{0};

  std::thread writer([&] {
    Wide w{};
    uint64_t n = 0;
    while (!stop.load(std::memory_order_relaxed)) {
      ++n;
      for (auto& x : w.v) x = n;
      slot.store(w);
      // A microsecond between stores leaves the reader windows to succeed in (on two cores a
      // writer storing back to back could starve it); stores still overlap loads constantly.
      // (20 us: a sanitizer build copies far slower, and two ctest jobs share the two cores.)
      const auto next = std::chrono::steady_clock::now() + std::chrono::microseconds(20);
      while (std::chrono::steady_clock::now() < next) {
      }
    }
    stored.store(n);
  });

  uint64_t loads = 0, torn = 0, backwards = 0, distinct = 0, last = 0;
  const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(200);
  while (std::chrono::steady_clock::now() < until) {
    Wide r{};
    if (!slot.load(r)) continue;
    ++loads;
    for (const auto x : r.v)
      if (x != r.v[0]) {
        ++torn;
        break;
      }
    if (r.v[0] < last) ++backwards;
    if (r.v[0] != last) ++distinct;
    last = r.v[0];
  }
  stop.store(true);
  writer.join();

  EXPECT_EQ(torn, 0u) << "of " << loads << " loads";
  EXPECT_EQ(backwards, 0u) << "of " << loads << " loads";
  EXPECT_GT(loads, 1000u);
  EXPECT_GT(distinct, 10u) << "the reader should have seen the writer progress";
  ASSERT_GT(stored.load(), 0u);
  EXPECT_EQ(slot.version(), stored.load());
  Wide final{};
  ASSERT_TRUE(slot.load(final));
  EXPECT_EQ(final.v[0], stored.load());
  EXPECT_EQ(final.v[23], stored.load());
}

}  // namespace
}  // namespace exo::rt
