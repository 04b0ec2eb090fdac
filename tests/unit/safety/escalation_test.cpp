// Escalation ladder of a silent 1 kHz stream, with synthetic time: deadline misses warn,
// 20 ms of silence is a controlled stop, 50 ms an e-stop, each naming the producer.
#include <gtest/gtest.h>

#include "safety_test_support.hpp"

namespace exo::safety {
namespace {

using test::Harness;
using test::ms;

TEST(SafetyEscalation, HealthyStackStaysOkWithoutEvents) {
  Harness h;
  h.run_ms(1000);
  EXPECT_EQ(h.sup.level(), Level::Ok);
  EXPECT_FALSE(h.sup.latched());
  EXPECT_STREQ(h.sup.cause(), "");
  EXPECT_EQ(h.sup.pending_events(), 0u);
  EXPECT_EQ(h.sup.active_cause_count(), 0);
}

TEST(SafetyEscalation, SilentStreamWarnsThenStopsThenEStopsNamingProducer) {
  Harness h;
  h.run_until(ms(100));
  test::drain(h.sup);
  h.stream("exo/actuator_command", false);  // last sample at 100 ms

  h.run_until(ms(105));  // 5 ms silent, 5 deadline misses: nothing beyond a warning
  EXPECT_EQ(h.sup.level(), Level::Warning);
  EXPECT_STREQ(h.sup.cause_source(), "controller");

  h.run_until(ms(119));  // 19 ms silent
  EXPECT_EQ(h.sup.level(), Level::Warning);

  h.step();  // 20 ms silent
  EXPECT_EQ(h.sup.level(), Level::ControlledStop);
  EXPECT_STREQ(h.sup.cause(), "stream exo/actuator_command from controller silent");
  EXPECT_STREQ(h.sup.cause_source(), "controller");

  h.run_until(ms(149));  // 49 ms silent
  EXPECT_EQ(h.sup.level(), Level::ControlledStop);

  h.step();  // 50 ms silent
  EXPECT_EQ(h.sup.level(), Level::EStop);
  EXPECT_TRUE(h.sup.latched());
  EXPECT_STREQ(h.sup.cause_source(), "controller");

  const auto events = test::drain(h.sup);
  ASSERT_EQ(events.size(), 3u);
  EXPECT_EQ(events[0].to, Level::Warning);
  EXPECT_EQ(events[0].time_ns, ms(103));  // third consecutive miss
  EXPECT_EQ(events[1].from, Level::Warning);
  EXPECT_EQ(events[1].to, Level::ControlledStop);
  EXPECT_EQ(events[1].time_ns, ms(120));
  EXPECT_EQ(events[2].from, Level::ControlledStop);
  EXPECT_EQ(events[2].to, Level::EStop);
  EXPECT_EQ(events[2].time_ns, ms(150));
  EXPECT_STREQ(events[2].source, "controller");
  EXPECT_STREQ(events[2].cause, "stream exo/actuator_command from controller silent");
}

TEST(SafetyEscalation, SilenceWithoutDeadlineEventsStillEscalatesOnTime) {
  // A vendor whose deadline timer cannot do 1 ms (Fast DDS 2.9) reports no misses: the
  // supervisor's own silence timer must still stop and e-stop on time.
  Harness h;
  h.dds_deadlines = false;
  h.run_until(ms(100));
  h.stream("human/estimate", false);
  h.run_until(ms(105));
  EXPECT_EQ(h.sup.level(), Level::Ok);
  h.run_until(ms(119));
  EXPECT_EQ(h.sup.level(), Level::Ok);
  h.step();
  EXPECT_EQ(h.sup.level(), Level::ControlledStop);
  EXPECT_STREQ(h.sup.cause_source(), "emg-inference");
  h.run_until(ms(150));
  EXPECT_EQ(h.sup.level(), Level::EStop);
  EXPECT_STREQ(h.sup.cause(), "stream human/estimate from emg-inference silent");
}

TEST(SafetyEscalation, ThresholdsComeFromThePolicy) {
  Policy p = test::stack_policy();
  p.streams[1].silence_controlled_stop_ns = ms(10);
  p.streams[1].silence_estop_ns = ms(30);
  Harness h(p);
  h.dds_deadlines = false;
  h.run_until(ms(50));
  h.stream("emg/raw", false);
  h.run_until(ms(59));
  EXPECT_EQ(h.sup.level(), Level::Ok);
  h.step();
  EXPECT_EQ(h.sup.level(), Level::ControlledStop);
  h.run_until(ms(79));
  EXPECT_EQ(h.sup.level(), Level::ControlledStop);
  h.step();
  EXPECT_EQ(h.sup.level(), Level::EStop);
  EXPECT_STREQ(h.sup.cause_source(), "exo-sim");
}

TEST(SafetyEscalation, TimeGoingBackwardsIsNoSilence) {
  Harness h;
  h.run_until(ms(100));
  h.sup.tick(ms(50));  // a caller bug must not be read as 2^63 ns of silence or crash
  EXPECT_EQ(h.sup.level(), Level::Ok);
}

}  // namespace
}  // namespace exo::safety
