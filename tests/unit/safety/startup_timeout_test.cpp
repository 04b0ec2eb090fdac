// A DDS deadline fires only after a first sample: a writer or a service that never starts is
// caught by the start-up timeout (5 s of supervisor start).
#include <gtest/gtest.h>

#include "safety_test_support.hpp"

namespace exo::safety {
namespace {

using test::Harness;
using test::ms;

TEST(SafetyStartupTimeout, StreamThatNeverStartsIsEStopAtTimeout) {
  Harness h;
  h.stream("human/estimate", false);
  h.run_until(ms(4999));
  EXPECT_EQ(h.sup.level(), Level::Ok);
  h.step();  // 5000 ms
  EXPECT_EQ(h.sup.level(), Level::EStop);
  EXPECT_STREQ(h.sup.cause(), "stream human/estimate from emg-inference never started");
  EXPECT_STREQ(h.sup.cause_source(), "emg-inference");
  const auto r = h.sup.request_reset("alice", "retry", h.now);
  EXPECT_FALSE(r.accepted);
  EXPECT_STREQ(r.reason, "stream human/estimate from emg-inference still not started");
}

TEST(SafetyStartupTimeout, CountsFromSupervisorStartNotFromZero) {
  Supervisor s(test::stack_policy());
  s.start(ms(1'000'000));
  s.tick(ms(1'000'000) + ms(4999));
  EXPECT_EQ(s.level(), Level::Ok);
  s.tick(ms(1'000'000) + ms(5000));
  EXPECT_EQ(s.level(), Level::EStop);
}

TEST(SafetyStartupTimeout, FirstTickStartsTheClockWhenStartIsNotCalled) {
  Supervisor s(test::stack_policy());
  s.tick(ms(300));
  s.tick(ms(300) + ms(4999));
  EXPECT_EQ(s.level(), Level::Ok);
  s.tick(ms(300) + ms(5000));
  EXPECT_EQ(s.level(), Level::EStop);
}

TEST(SafetyStartupTimeout, ServiceThatNeverStartsIsEStopNamingIt) {
  Harness h;
  h.service("controller", false);
  h.run_until(ms(4999));
  EXPECT_EQ(h.sup.level(), Level::Ok);
  h.step();
  EXPECT_EQ(h.sup.level(), Level::EStop);
  EXPECT_STREQ(h.sup.cause(), "service controller never started");
  EXPECT_STREQ(h.sup.cause_source(), "controller");
}

TEST(SafetyStartupTimeout, LateButInTimeStartIsFine) {
  Harness h;
  h.stream("exo/actuator_command", false);
  h.run_until(ms(4900));
  h.stream("exo/actuator_command", true);
  h.run_until(ms(6000));
  EXPECT_EQ(h.sup.level(), Level::Ok);
  EXPECT_EQ(h.sup.pending_events(), 0u);
}

}  // namespace
}  // namespace exo::safety
