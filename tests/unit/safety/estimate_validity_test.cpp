// The human estimate's validity flags (a bit a problem, 0 = valid): invalid at once is a warning,
// invalid for the policy's time (100 ms) is a controlled stop.
#include <gtest/gtest.h>

#include "safety_test_support.hpp"

namespace exo::safety {
namespace {

using test::Harness;
using test::ms;

TEST(SafetyEstimateValidity, InvalidWarnsAtOnceAndStopsAfterHold) {
  Harness h;
  h.run_until(ms(50));
  h.validity_flags = 4;  // electrode off
  h.step();  // 51 ms: first invalid estimate
  EXPECT_EQ(h.sup.level(), Level::Warning);
  EXPECT_STREQ(h.sup.cause(), "estimate human/estimate invalid");
  EXPECT_STREQ(h.sup.cause_source(), "emg-inference");
  h.run_until(ms(150));  // invalid for 99 ms
  EXPECT_EQ(h.sup.level(), Level::Warning);
  h.step();  // 100 ms
  EXPECT_EQ(h.sup.level(), Level::ControlledStop);
  EXPECT_STREQ(h.sup.cause(), "estimate human/estimate invalid too long");
  EXPECT_TRUE(test::contains(h.sup.cause_detail(), "0x00000004")) << h.sup.cause_detail();
}

TEST(SafetyEstimateValidity, ShortDropoutsRestartTheTimer) {
  Harness h;
  h.run_until(ms(10));
  for (int i = 0; i < 10; ++i) {
    h.validity_flags = 2;  // saturation burst
    h.run_ms(90);
    h.validity_flags = 0;
    h.run_ms(5);
  }
  EXPECT_LE(h.sup.level(), Level::Warning);
  EXPECT_FALSE(h.sup.latched());
}

TEST(SafetyEstimateValidity, EscalatesOnTickEvenWhenNoNewEstimateArrives) {
  Supervisor s(test::stack_policy());
  s.start(0);
  s.check_estimate(1, ms(1));
  s.tick(ms(100));  // invalid for 99 ms, no further estimate
  EXPECT_EQ(s.level(), Level::Warning);
  s.tick(ms(101));
  EXPECT_EQ(s.level(), Level::ControlledStop);
  EXPECT_STREQ(s.cause(), "estimate human/estimate invalid too long");
}

TEST(SafetyEstimateValidity, OnlyMaskedBitsMatter) {
  Policy p = test::stack_policy();
  p.estimate.invalid_flags_mask = 0x7;  // "not calibrated" (8) tolerated, e.g. on a bench
  Harness h(p);
  h.validity_flags = 0x8;
  h.run_ms(200);
  EXPECT_EQ(h.sup.level(), Level::Ok);
  h.validity_flags = 0x9;  // plus non-finite
  h.step();
  EXPECT_EQ(h.sup.level(), Level::Warning);
}

TEST(SafetyEstimateValidity, AnyProblemBitIsInvalidByDefault) {
  for (uint32_t bit = 0; bit < 32; ++bit) {
    Supervisor s(test::stack_policy());
    s.start(0);
    s.check_estimate(0, ms(1));
    EXPECT_EQ(s.level(), Level::Ok);
    s.check_estimate(1u << bit, ms(2));
    EXPECT_EQ(s.level(), Level::Warning) << bit;
  }
}

}  // namespace
}  // namespace exo::safety
