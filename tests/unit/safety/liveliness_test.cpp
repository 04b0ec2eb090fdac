// Liveliness lost (the writer is gone) is an e-stop naming the producer, latched.
#include <gtest/gtest.h>

#include "safety_test_support.hpp"

namespace exo::safety {
namespace {

using test::Harness;
using test::ms;

TEST(SafetyLiveliness, LostIsEStopNamingProducer) {
  Harness h;
  h.run_until(ms(100));
  test::drain(h.sup);
  h.sup.on_liveliness(h.sup.stream_index("human/estimate"), false, ms(100) + 300);
  EXPECT_EQ(h.sup.level(), Level::EStop);
  EXPECT_TRUE(h.sup.latched());
  EXPECT_STREQ(h.sup.cause(), "stream human/estimate from emg-inference lost liveliness");
  EXPECT_STREQ(h.sup.cause_source(), "emg-inference");
  const auto events = test::drain(h.sup);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].from, Level::Ok);
  EXPECT_EQ(events[0].to, Level::EStop);
  EXPECT_EQ(events[0].time_ns, ms(100) + 300);
  EXPECT_STREQ(events[0].source, "emg-inference");
}

TEST(SafetyLiveliness, StaysLatchedWhenTheWriterComesBack) {
  Harness h;
  h.run_until(ms(100));
  const int k = h.sup.stream_index("exo/actuator_command");
  h.sup.on_liveliness(k, false, ms(100));
  h.sup.on_liveliness(k, true, ms(101));
  h.run_ms(1000);
  EXPECT_EQ(h.sup.level(), Level::EStop);
  EXPECT_STREQ(h.sup.cause(), "stream exo/actuator_command from controller lost liveliness");
  EXPECT_EQ(h.sup.active_cause_count(), 0);
  EXPECT_TRUE(h.sup.request_reset("alice", "controller restarted", h.now).accepted);
  EXPECT_EQ(h.sup.level(), Level::Ok);
}

TEST(SafetyLiveliness, ResetRefusedWhileStillNotAlive) {
  Harness h;
  h.run_until(ms(100));
  const int k = h.sup.stream_index("exo/joint_state");
  h.stream("exo/joint_state", false);
  h.sup.on_liveliness(k, false, ms(100));
  const ResetResult r = h.sup.request_reset("alice", "try", ms(101));
  EXPECT_FALSE(r.accepted);
  EXPECT_TRUE(test::contains(r.reason, "exo/joint_state")) << r.reason;
  EXPECT_TRUE(test::contains(r.reason, "exo-sim")) << r.reason;
}

}  // namespace
}  // namespace exo::safety
