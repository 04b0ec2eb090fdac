// Events: every transition carries from, to, cause, source and time; the ring has a fixed
// capacity, drops (and counts) what does not fit, and hands events out oldest first.
#include <gtest/gtest.h>

#include <string>

#include "safety_test_support.hpp"

namespace exo::safety {
namespace {

using test::Harness;
using test::ms;

TEST(SafetyEvents, TransitionsCarryFromToCauseSourceAndTime) {
  Harness h;
  h.run_until(ms(10));
  h.joint.spring_torque_nm = 75.0;
  h.step();  // 11 ms: warning
  h.run_until(ms(101));  // heartbeats at 1 and 101 ms
  h.service("emg-inference", false);
  h.run_until(ms(601));  // last heartbeat 101 ms: lost at 601 ms
  ASSERT_EQ(h.sup.level(), Level::EStop);
  const auto events = test::drain(h.sup);
  ASSERT_EQ(events.size(), 2u);

  EXPECT_EQ(events[0].time_ns, ms(11));
  EXPECT_EQ(events[0].from, Level::Ok);
  EXPECT_EQ(events[0].to, Level::Warning);
  EXPECT_STREQ(events[0].cause, "exo/joint_state.spring_torque_nm above warning limit");
  EXPECT_STREQ(events[0].source, "exo-sim");
  EXPECT_TRUE(test::contains(events[0].detail, "75.0 Nm")) << events[0].detail;

  EXPECT_EQ(events[1].time_ns, ms(601));
  EXPECT_EQ(events[1].from, Level::Warning);
  EXPECT_EQ(events[1].to, Level::EStop);
  EXPECT_STREQ(events[1].cause, "service emg-inference lost");
  EXPECT_STREQ(events[1].source, "emg-inference");
  Event none;
  EXPECT_FALSE(h.sup.pop_event(none));
}

TEST(SafetyEvents, OverflowIsCountedAndTheOldestAreKept) {
  Supervisor s(test::stack_policy());
  s.start(0);
  const int n = static_cast<int>(kEventCapacity) + 44;
  for (int i = 0; i < n; ++i) s.request_estop("exoctl", "press " + std::to_string(i), ms(1) + i);
  EXPECT_EQ(s.pending_events(), kEventCapacity);
  EXPECT_EQ(s.events_dropped(), 44u);
  Event e;
  ASSERT_TRUE(s.pop_event(e));
  EXPECT_EQ(e.time_ns, ms(1));
  EXPECT_STREQ(e.cause, "e-stop requested: press 0");
  // Room again after draining one.
  s.request_estop("exoctl", "late", ms(2));
  EXPECT_EQ(s.pending_events(), kEventCapacity);
  EXPECT_EQ(s.events_dropped(), 44u);
  int count = 1;
  Event last;
  while (s.pop_event(e)) {
    ++count;
    last = e;
  }
  EXPECT_EQ(count, static_cast<int>(kEventCapacity) + 1);
  EXPECT_STREQ(last.cause, "e-stop requested: late");
  EXPECT_EQ(s.pending_events(), 0u);
}

TEST(SafetyEvents, LongTextsAreTruncatedAndTerminated) {
  Supervisor s(test::stack_policy());
  const std::string long_text(500, 'x');
  s.request_estop(long_text, long_text, ms(1));
  Event e;
  ASSERT_TRUE(s.pop_event(e));
  EXPECT_EQ(std::string(e.cause).size(), sizeof(e.cause) - 1);
  EXPECT_EQ(std::string(e.source).size(), sizeof(e.source) - 1);
  EXPECT_EQ(std::string(e.detail).size(), sizeof(e.detail) - 1);
}

TEST(SafetyEvents, LevelNames) {
  EXPECT_STREQ(to_string(Level::Ok), "ok");
  EXPECT_STREQ(to_string(Level::Warning), "warning");
  EXPECT_STREQ(to_string(Level::ControlledStop), "controlled-stop");
  EXPECT_STREQ(to_string(Level::EStop), "e-stop");
}

}  // namespace
}  // namespace exo::safety
