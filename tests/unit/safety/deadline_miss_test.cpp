// Deadline misses: a single miss (a scheduling stall on a non-RT kernel) is counted, never
// escalated; consecutive misses warn; the warning clears by itself after its hold.
#include <gtest/gtest.h>

#include "safety_test_support.hpp"

namespace exo::safety {
namespace {

using test::Harness;
using test::ms;

TEST(SafetyDeadlineMiss, SingleMissesAreCountedNotEscalated) {
  Harness h;
  const int k = h.sup.stream_index("exo/joint_state");
  h.run_until(ms(10));
  for (int i = 0; i < 500; ++i) {
    h.sup.on_deadline_missed(k, h.now + ms(1) / 2);  // a false miss between two samples
    h.step();
  }
  EXPECT_EQ(h.sup.level(), Level::Ok);
  EXPECT_EQ(h.sup.pending_events(), 0u);
  EXPECT_EQ(h.sup.stream_stats(k).deadline_misses, 500u);
}

TEST(SafetyDeadlineMiss, TwoInARowAreNotAWarningThreeAre) {
  Harness h;
  const int k = h.sup.stream_index("emg/raw");
  h.run_until(ms(10));
  h.sup.on_deadline_missed(k, h.now + 1);
  h.sup.on_deadline_missed(k, h.now + 2);
  EXPECT_EQ(h.sup.level(), Level::Ok);
  h.sup.on_deadline_missed(k, h.now + 3);
  EXPECT_EQ(h.sup.level(), Level::Warning);
  EXPECT_STREQ(h.sup.cause(), "stream emg/raw from exo-sim missing deadlines");
  EXPECT_STREQ(h.sup.cause_source(), "exo-sim");
  EXPECT_EQ(h.sup.stream_stats(k).deadline_misses, 3u);
}

TEST(SafetyDeadlineMiss, ASampleResetsTheRun) {
  Harness h;
  const int k = h.sup.stream_index("emg/raw");
  h.run_until(ms(10));
  for (int run = 0; run < 50; ++run) {
    h.sup.on_deadline_missed(k, h.now + 1);
    h.sup.on_deadline_missed(k, h.now + 2);
    h.step();  // a sample arrives: the run of misses starts again
  }
  EXPECT_EQ(h.sup.level(), Level::Ok);
  EXPECT_EQ(h.sup.stream_stats(k).deadline_misses, 100u);
}

TEST(SafetyDeadlineMiss, WarningClearsAfterHoldOnceSamplesResume) {
  Harness h;
  h.run_until(ms(10));
  h.stream("emg/raw", false);
  h.run_until(ms(14));  // 4 misses
  ASSERT_EQ(h.sup.level(), Level::Warning);
  h.stream("emg/raw", true);
  h.step();  // 15 ms: cause gone, hold of 100 ms starts
  h.run_until(ms(114));
  EXPECT_EQ(h.sup.level(), Level::Warning);
  h.step();  // 115 ms
  EXPECT_EQ(h.sup.level(), Level::Ok);
  EXPECT_FALSE(h.sup.latched());
  const auto events = test::drain(h.sup);
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[1].from, Level::Warning);
  EXPECT_EQ(events[1].to, Level::Ok);
  EXPECT_EQ(events[1].time_ns, ms(115));
  EXPECT_TRUE(test::contains(events[1].detail, "cleared"));
}

TEST(SafetyDeadlineMiss, WarningThresholdComesFromThePolicy) {
  Policy p = test::stack_policy();
  p.streams[0].consecutive_misses_warning = 5;
  Harness h(p);
  const int k = h.sup.stream_index("exo/joint_state");
  h.run_until(ms(10));
  for (int i = 1; i <= 4; ++i) h.sup.on_deadline_missed(k, h.now + i);
  EXPECT_EQ(h.sup.level(), Level::Ok);
  h.sup.on_deadline_missed(k, h.now + 5);
  EXPECT_EQ(h.sup.level(), Level::Warning);
}

TEST(SafetyDeadlineMiss, UnknownStreamIsIgnoredAndCounted) {
  Harness h;
  h.sup.on_deadline_missed(-1, ms(1));
  h.sup.on_deadline_missed(99, ms(1));
  h.sup.on_sample(4, ms(1), 1);
  h.sup.on_liveliness(-7, false, ms(1));
  h.sup.on_heartbeat(3, ms(1), 2);
  EXPECT_EQ(h.sup.ignored_calls(), 5u);
  EXPECT_EQ(h.sup.level(), Level::Ok);
  EXPECT_EQ(h.sup.stream_stats(99).samples, 0u);
  EXPECT_EQ(h.sup.stream_index("no/such_topic"), -1);
  EXPECT_EQ(h.sup.service_index("no-such-service"), -1);
}

}  // namespace
}  // namespace exo::safety
