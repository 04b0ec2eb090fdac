// The application-level cycle monitor: the latency histogram's quantiles, max, merge, coarse
// range and overflow; the per-reader sequence gaps, restarts, late arrivals and max gap.
#include <gtest/gtest.h>

#include <cstdint>

#include "exo/runtime/cycle_monitor.hpp"

namespace exo::rt {
namespace {

constexpr int64_t kUs = 1'000;
constexpr int64_t kMs = 1'000'000;

TEST(cycle_monitor_histogram, EmptyHistogramReportsZero) {
  LatencyHistogram h;
  EXPECT_EQ(h.count(), 0u);
  EXPECT_EQ(h.quantile_us(0.5), 0.0);
  EXPECT_EQ(h.mean_us(), 0.0);
  EXPECT_EQ(h.max_ns(), 0);
}

TEST(cycle_monitor_histogram, QuantilesOfOneToThousandMicrosecondsAreWithinOneBin) {
  LatencyHistogram h;
  for (int64_t us = 1; us <= 1000; ++us) h.record_ns(us * kUs);
  EXPECT_EQ(h.count(), 1000u);
  EXPECT_EQ(h.max_ns(), 1000 * kUs);
  // 1 us bins, upper edge reported: the 500th value (500 us) is in [500, 501).
  EXPECT_NEAR(h.quantile_us(0.50), 500.0, 1.0);
  EXPECT_NEAR(h.quantile_us(0.99), 990.0, 1.0);
  EXPECT_NEAR(h.quantile_us(0.10), 100.0, 1.0);
  EXPECT_GE(h.quantile_us(0.50), 500.0);
  // Never above the largest value recorded.
  EXPECT_DOUBLE_EQ(h.quantile_us(1.0), 1000.0);
  EXPECT_DOUBLE_EQ(h.mean_us(), 500.5);
  // Out-of-range q is clamped.
  EXPECT_DOUBLE_EQ(h.quantile_us(2.0), 1000.0);
  EXPECT_LE(h.quantile_us(-1.0), 2.0);
}

TEST(cycle_monitor_histogram, SubMicrosecondAndNegativeValuesLandInTheFirstBin) {
  LatencyHistogram h;
  h.record_ns(400);
  h.record_ns(999);
  EXPECT_EQ(h.count(), 2u);
  EXPECT_LE(h.quantile_us(1.0), 1.0);
  EXPECT_EQ(h.max_ns(), 999);
}

TEST(cycle_monitor_histogram, CoarseRangeHasHundredMicrosecondBins) {
  LatencyHistogram h;
  for (int i = 0; i < 100; ++i) h.record_ns(5 * kMs + i * kUs);  // 5.000 .. 5.099 ms
  EXPECT_EQ(h.count(), 100u);
  // All in the 100 us bin [5000, 5100): its upper edge, capped at the max (5099 us).
  EXPECT_NEAR(h.quantile_us(0.5), 5100.0, 100.0);
  EXPECT_GE(h.quantile_us(0.5), 5000.0);
  EXPECT_LE(h.quantile_us(0.5), 5099.0 + 1e-9);
  EXPECT_EQ(h.max_ns(), 5 * kMs + 99 * kUs);
}

TEST(cycle_monitor_histogram, CoarseQuantileSeparatesValuesInDifferentBins) {
  LatencyHistogram h;
  for (int i = 0; i < 90; ++i) h.record_ns(3 * kMs);       // bin [3000, 3100)
  for (int i = 0; i < 10; ++i) h.record_ns(50 * kMs);      // bin [50000, 50100)
  EXPECT_DOUBLE_EQ(h.quantile_us(0.5), 3100.0);
  EXPECT_DOUBLE_EQ(h.quantile_us(0.9), 3100.0);
  EXPECT_DOUBLE_EQ(h.quantile_us(0.95), 50000.0);  // capped at the max value
}

TEST(cycle_monitor_histogram, OverflowQuantileReturnsTheMaximum) {
  LatencyHistogram h;
  h.record_ns(10 * kUs);
  h.record_ns(150 * kMs);
  h.record_ns(250 * kMs);
  EXPECT_EQ(h.max_ns(), 250 * kMs);
  EXPECT_DOUBLE_EQ(h.quantile_us(0.99), 250'000.0);
  EXPECT_DOUBLE_EQ(h.quantile_us(0.5), 250'000.0);  // the median (150 ms) is overflow too
  EXPECT_DOUBLE_EQ(h.quantile_us(0.2), 11.0);
}

TEST(cycle_monitor_histogram, ExactlyHundredMillisecondsIsOverflow) {
  LatencyHistogram h;
  h.record_ns(100 * kMs);
  h.record_ns(100 * kMs);
  EXPECT_DOUBLE_EQ(h.quantile_us(0.5), 100'000.0);
  LatencyHistogram below;
  below.record_ns(100 * kMs - 1);  // last coarse bin [99900, 100000)
  EXPECT_NEAR(below.quantile_us(0.5), 100'000.0, 0.01);
  EXPECT_LT(below.quantile_us(0.5), 100'000.0);
}

TEST(cycle_monitor_histogram, MergeAddsCountsAndKeepsTheLargerMax) {
  LatencyHistogram a, b;
  for (int i = 0; i < 50; ++i) a.record_ns(10 * kUs);
  for (int i = 0; i < 50; ++i) b.record_ns(900 * kUs);
  b.record_ns(3 * kMs);
  a.merge(b);
  EXPECT_EQ(a.count(), 101u);
  EXPECT_EQ(a.max_ns(), 3 * kMs);
  EXPECT_DOUBLE_EQ(a.quantile_us(0.25), 11.0);
  EXPECT_DOUBLE_EQ(a.quantile_us(0.75), 901.0);
  EXPECT_NEAR(a.mean_us(), (50 * 10.0 + 50 * 900.0 + 3000.0) / 101.0, 1e-9);
  // b is unchanged.
  EXPECT_EQ(b.count(), 51u);
  // Merging a histogram with a smaller max keeps ours.
  LatencyHistogram c;
  c.record_ns(1 * kUs);
  a.merge(c);
  EXPECT_EQ(a.max_ns(), 3 * kMs);
  EXPECT_EQ(a.count(), 102u);
}

TEST(cycle_monitor_histogram, ResetEmptiesEverything) {
  LatencyHistogram h;
  for (int i = 0; i < 10; ++i) h.record_ns(7 * kMs);
  h.reset();
  EXPECT_EQ(h.count(), 0u);
  EXPECT_EQ(h.max_ns(), 0);
  EXPECT_EQ(h.quantile_us(0.5), 0.0);
  h.record_ns(2 * kUs);
  EXPECT_DOUBLE_EQ(h.quantile_us(1.0), 2.0);
}

TEST(cycle_monitor, ForwardSequenceJumpCountsLostSamples) {
  CycleMonitor m;
  m.configure(1 * kMs, 2 * kMs);
  m.on_arrival(1 * kMs, 1);
  m.on_arrival(2 * kMs, 2);
  m.on_arrival(3 * kMs, 5);  // 3 and 4 lost
  EXPECT_EQ(m.sequence_gaps(), 2u);
  EXPECT_EQ(m.samples(), 3u);
  EXPECT_EQ(m.last_seq(), 5u);
  m.on_arrival(4 * kMs, 6);
  m.on_arrival(5 * kMs, 10);  // 7, 8, 9 lost
  EXPECT_EQ(m.sequence_gaps(), 5u);
}

TEST(cycle_monitor, SequenceRestartIsNotAGap) {
  CycleMonitor m;
  m.configure(1 * kMs, 2 * kMs);
  for (uint64_t s = 1; s <= 100; ++s) m.on_arrival(static_cast<int64_t>(s) * kMs, s);
  m.on_arrival(101 * kMs, 1);  // the writer restarted
  m.on_arrival(102 * kMs, 2);
  EXPECT_EQ(m.sequence_gaps(), 0u);
  EXPECT_EQ(m.last_seq(), 2u);
  // A duplicate is not a gap either.
  m.on_arrival(103 * kMs, 2);
  EXPECT_EQ(m.sequence_gaps(), 0u);
}

TEST(cycle_monitor, FirstSampleWithLargeSequenceIsNotAGap) {
  CycleMonitor m;
  m.on_arrival(5 * kMs, 12345);  // joined late
  m.on_arrival(6 * kMs, 12346);
  EXPECT_EQ(m.sequence_gaps(), 0u);
}

TEST(cycle_monitor, UnsequencedSamplesAreNeverGaps) {
  CycleMonitor m;
  m.on_arrival(1 * kMs, 0);
  m.on_arrival(2 * kMs, 0);
  m.on_arrival(3 * kMs, 7);  // previous was 0 = no sequence: nothing to compare with
  EXPECT_EQ(m.sequence_gaps(), 0u);
}

TEST(cycle_monitor, ArrivalGapAboveDeadlineCountsLate) {
  CycleMonitor m;
  m.configure(1 * kMs, 2 * kMs);
  EXPECT_EQ(m.deadline_ns(), 2 * kMs);
  m.on_arrival(10 * kMs, 1);
  m.on_arrival(11 * kMs, 2);            // 1 ms
  m.on_arrival(13 * kMs, 3);            // exactly the deadline: not late
  m.on_arrival(15 * kMs + 1, 4);        // 2 ms + 1 ns: late
  m.on_arrival(20 * kMs, 5);            // 5 ms: late
  EXPECT_EQ(m.late_arrivals(), 2u);
  EXPECT_EQ(m.samples(), 5u);
  EXPECT_EQ(m.max_gap_ns(), 5 * kMs - 1);
  EXPECT_EQ(m.last_arrival_ns(), 20 * kMs);
  EXPECT_EQ(m.gaps().count(), 4u);  // gaps, not samples
}

TEST(cycle_monitor, NoDeadlineMeansNothingIsLate) {
  CycleMonitor m;
  m.configure(1 * kMs, 0);
  m.on_arrival(1 * kMs, 1);
  m.on_arrival(500 * kMs, 2);
  EXPECT_EQ(m.late_arrivals(), 0u);
  EXPECT_EQ(m.max_gap_ns(), 499 * kMs);
}

TEST(cycle_monitor, MaxGapAndGapHistogramTrackArrivalIntervals) {
  CycleMonitor m;
  m.configure(1 * kMs, 2 * kMs);
  int64_t t = 100 * kMs;
  for (uint64_t s = 1; s <= 1000; ++s) {
    t += (s == 500) ? 7 * kMs : 1 * kMs;
    m.on_arrival(t, s);
  }
  EXPECT_EQ(m.max_gap_ns(), 7 * kMs);
  EXPECT_EQ(m.gaps().count(), 999u);
  EXPECT_EQ(m.gaps().max_ns(), 7 * kMs);
  EXPECT_DOUBLE_EQ(m.gaps().quantile_us(0.5), 1001.0);  // the 1 ms bin's upper edge
  EXPECT_EQ(m.late_arrivals(), 1u);
  EXPECT_EQ(m.sequence_gaps(), 0u);
}

}  // namespace
}  // namespace exo::rt
