// Heartbeats: a service silent for its timeout is an e-stop naming it; a service reporting the
// error lifecycle state is a controlled stop.
#include <gtest/gtest.h>

#include "safety_test_support.hpp"

namespace exo::safety {
namespace {

using test::Harness;
using test::ms;

TEST(SafetyHeartbeat, TimeoutIsEStopNamingTheService) {
  Harness h;
  h.run_until(ms(201));  // heartbeats at 1, 101, 201 ms
  h.service("controller", false);
  h.run_until(ms(700));  // 499 ms since the last heartbeat
  EXPECT_EQ(h.sup.level(), Level::Ok);
  h.step();              // 500 ms
  EXPECT_EQ(h.sup.level(), Level::EStop);
  EXPECT_STREQ(h.sup.cause(), "service controller lost");
  EXPECT_STREQ(h.sup.cause_source(), "controller");
  const auto events = test::drain(h.sup);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_STREQ(events[0].source, "controller");
  EXPECT_EQ(events[0].time_ns, ms(701));
  EXPECT_TRUE(test::contains(events[0].detail, "500.0 ms")) << events[0].detail;

  const auto r = h.sup.request_reset("bob", "checked", h.now);
  EXPECT_FALSE(r.accepted);
  EXPECT_STREQ(r.reason, "service controller still lost");

  h.service("controller", true);
  h.run_until(ms(802));  // heartbeat at 801 ms
  EXPECT_EQ(h.sup.level(), Level::EStop);  // latched
  EXPECT_TRUE(h.sup.request_reset("bob", "controller restarted", h.now).accepted);
  EXPECT_EQ(h.sup.level(), Level::Ok);
}

TEST(SafetyHeartbeat, TimeoutComesFromThePolicy) {
  Policy p = test::stack_policy();
  p.services[1].heartbeat_timeout_ns = ms(250);
  Harness h(p);
  h.run_until(ms(101));
  h.service("emg-inference", false);
  h.run_until(ms(350));
  EXPECT_EQ(h.sup.level(), Level::Ok);
  h.step();
  EXPECT_EQ(h.sup.level(), Level::EStop);
  EXPECT_STREQ(h.sup.cause_source(), "emg-inference");
}

TEST(SafetyHeartbeat, ErrorLifecycleIsControlledStop) {
  Harness h;
  h.run_until(ms(150));
  h.lifecycle[static_cast<std::size_t>(h.sup.service_index("emg-inference"))] =
      static_cast<uint8_t>(Lifecycle::Error);
  h.run_until(ms(201));
  EXPECT_EQ(h.sup.level(), Level::ControlledStop);
  EXPECT_STREQ(h.sup.cause(), "service emg-inference in error state");
  EXPECT_STREQ(h.sup.cause_source(), "emg-inference");
  const auto r = h.sup.request_reset("bob", "x", h.now);
  EXPECT_FALSE(r.accepted);
  EXPECT_STREQ(r.reason, "service emg-inference still in error state");
}

TEST(SafetyHeartbeat, InactiveOrFinalizedIsNotAnErrorByItself) {
  Harness h;
  h.lifecycle[0] = static_cast<uint8_t>(Lifecycle::Inactive);
  h.lifecycle[2] = static_cast<uint8_t>(Lifecycle::Unconfigured);
  h.run_ms(1000);
  EXPECT_EQ(h.sup.level(), Level::Ok);
}

}  // namespace
}  // namespace exo::safety
