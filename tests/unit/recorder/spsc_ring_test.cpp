// SpscRing: the lock-free hand-over from the DDS callback to the recorder's writer thread.
// Capacity, full/empty, order across wrap-around, no allocation on push, and a two-thread run
// where every pushed sample arrives once, in order and untorn.
#include "exo/recording/spsc_ring.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <thread>
#include <vector>

#include "allocation_counter.hpp"

namespace exo::recording {
namespace {

TEST(spsc_ring, CapacityIsRoundedUpToAPowerOfTwo) {
  EXPECT_EQ(SpscRing<int>(1).capacity(), 2u);
  EXPECT_EQ(SpscRing<int>(4096).capacity(), 4096u);
  EXPECT_EQ(SpscRing<int>(4097).capacity(), 8192u);
  EXPECT_EQ(SpscRing<int>(100).capacity(), 128u);
}

TEST(spsc_ring, RefusesWhenFullAndAcceptsAgainAfterADrain) {
  SpscRing<int> ring(8);
  for (int i = 0; i < 8; ++i) EXPECT_TRUE(ring.try_push(i)) << i;
  EXPECT_FALSE(ring.try_push(99));
  EXPECT_EQ(ring.size(), 8u);
  std::vector<int> got;
  EXPECT_EQ(ring.drain([&](const int& v) { got.push_back(v); }, 3), 3u);
  EXPECT_EQ(got, (std::vector<int>{0, 1, 2}));
  for (int i = 8; i < 11; ++i) EXPECT_TRUE(ring.try_push(i));
  EXPECT_FALSE(ring.try_push(99));
  got.clear();
  EXPECT_EQ(ring.drain([&](const int& v) { got.push_back(v); }), 8u);
  EXPECT_EQ(got, (std::vector<int>{3, 4, 5, 6, 7, 8, 9, 10}));
  EXPECT_EQ(ring.size(), 0u);
}

TEST(spsc_ring, EmptyRingPopsNothing) {
  SpscRing<int> ring(4);
  int out = 42;
  EXPECT_FALSE(ring.try_pop(out));
  EXPECT_EQ(out, 42);
  EXPECT_EQ(ring.drain([](const int&) { FAIL() << "called on an empty ring"; }), 0u);
}

TEST(spsc_ring, KeepsOrderAcrossManyWrapArounds) {
  SpscRing<uint64_t> ring(16);
  uint64_t next_in = 0, next_out = 0;
  for (int round = 0; round < 1000; ++round) {
    const int n = 1 + round % 16;
    for (int i = 0; i < n; ++i) ASSERT_TRUE(ring.try_push(next_in++));
    ring.drain([&](const uint64_t& v) { ASSERT_EQ(v, next_out++); });
  }
  EXPECT_EQ(next_in, next_out);
}

struct Sample {
  uint64_t seq;
  double values[12];
  char text[32];
};

TEST(spsc_ring, PushDoesNotAllocate) {
  SpscRing<Sample> ring(4096);  // all storage here
  Sample s{};
  long allocations = 0;
  {
    test::AllocationScope scope;
    for (uint64_t i = 0; i < 10000; ++i) {
      s.seq = i;
      if (!ring.try_push(s)) ring.drain([](const Sample&) {});
    }
    allocations = scope.count();
  }
  EXPECT_EQ(allocations, 0);
}

// Every field of a slot equals its sequence number: a torn or stale slot shows up as unequal.
TEST(spsc_ring, TwoThreadsDeliverEverySampleOnceInOrderUntorn) {
  constexpr uint64_t kSamples = 2'000'000;
  SpscRing<Sample> ring(1024);
  std::atomic<bool> done{false};
  uint64_t refused = 0;
  std::thread producer([&] {
    Sample s{};
    for (uint64_t i = 1; i <= kSamples; ++i) {
      s.seq = i;
      for (double& v : s.values) v = static_cast<double>(i);
      while (!ring.try_push(s)) ++refused;  // a slow consumer: retry (the recorder counts instead)
    }
    done.store(true, std::memory_order_release);
  });
  uint64_t expected = 1, bad = 0;
  for (;;) {
    const bool finished = done.load(std::memory_order_acquire);
    ring.drain([&](const Sample& s) {
      if (s.seq != expected) ++bad;
      for (const double v : s.values)
        if (v != static_cast<double>(s.seq)) ++bad;
      expected = s.seq + 1;
    });
    if (finished && ring.size() == 0) break;
  }
  producer.join();
  EXPECT_EQ(bad, 0u);
  EXPECT_EQ(expected, kSamples + 1);
  std::printf("  %llu pushes refused while the consumer lagged\n",
              static_cast<unsigned long long>(refused));
}

// The recorder's use: a producer that never waits and counts what the full ring refused.
TEST(spsc_ring, RefusedPushesPlusDeliveredEqualOffered) {
  constexpr uint64_t kOffered = 200'000;
  SpscRing<uint64_t> ring(64);
  std::atomic<bool> done{false};
  std::atomic<uint64_t> refused{0};
  std::thread producer([&] {
    for (uint64_t i = 1; i <= kOffered; ++i)
      if (!ring.try_push(i)) refused.fetch_add(1, std::memory_order_relaxed);
    done.store(true, std::memory_order_release);
  });
  uint64_t delivered = 0, last = 0;
  bool increasing = true;
  for (;;) {
    const bool finished = done.load(std::memory_order_acquire);
    ring.drain([&](const uint64_t& v) {
      increasing = increasing && v > last;
      last = v;
      ++delivered;
    });
    if (finished && ring.size() == 0) break;
    std::this_thread::yield();
  }
  producer.join();
  EXPECT_TRUE(increasing);
  EXPECT_EQ(delivered + refused.load(), kOffered);
}

}  // namespace
}  // namespace exo::recording
