// The e-stop latch and the operator reset: the latch holds after its cause cleared; a reset is
// refused (and recorded) while a stop cause persists, naming it, or without operator or reason;
// accepted, the level returns to that of the causes still active.
#include <gtest/gtest.h>

#include "safety_test_support.hpp"

namespace exo::safety {
namespace {

using test::Harness;
using test::ms;

// A stack whose controller went silent long enough for an e-stop, at 160 ms.
Harness silent_controller() {
  Harness h;
  h.run_until(ms(100));
  h.stream("exo/actuator_command", false);
  h.run_until(ms(160));
  return h;
}

TEST(SafetyLatch, HoldsAfterTheCauseClears) {
  Harness h = silent_controller();
  ASSERT_EQ(h.sup.level(), Level::EStop);
  h.stream("exo/actuator_command", true);
  h.run_ms(2000);
  EXPECT_EQ(h.sup.level(), Level::EStop);
  EXPECT_TRUE(h.sup.latched());
  EXPECT_STREQ(h.sup.cause(), "stream exo/actuator_command from controller silent");
  EXPECT_STREQ(h.sup.cause_source(), "controller");
  EXPECT_EQ(h.sup.active_cause_count(), 0);
}

TEST(SafetyLatch, ResetRefusedWhileCausePersistsNamingIt) {
  Harness h = silent_controller();
  test::drain(h.sup);
  const ResetResult r = h.sup.request_reset("alice", "looks fine", h.now);
  EXPECT_FALSE(r.accepted);
  EXPECT_STREQ(r.reason, "stream exo/actuator_command from controller still silent");
  EXPECT_EQ(h.sup.level(), Level::EStop);
  const auto events = test::drain(h.sup);
  ASSERT_EQ(events.size(), 1u);  // the refusal is recorded
  EXPECT_EQ(events[0].from, Level::EStop);
  EXPECT_EQ(events[0].to, Level::EStop);
  EXPECT_STREQ(events[0].source, "alice");
  EXPECT_STREQ(events[0].cause, "reset refused: stream exo/actuator_command from controller still silent");
  EXPECT_STREQ(events[0].detail, "looks fine");
  EXPECT_EQ(events[0].time_ns, h.now);
}

TEST(SafetyLatch, RefusalCountsFurtherPersistingCauses) {
  Harness h = silent_controller();
  h.service("controller", false);
  h.run_until(ms(800));
  const ResetResult r = h.sup.request_reset("alice", "x", h.now);
  EXPECT_FALSE(r.accepted);
  EXPECT_STREQ(r.reason, "stream exo/actuator_command from controller still silent (and 1 more)");
}

TEST(SafetyLatch, ResetRefusedWithoutOperatorOrReason) {
  Harness h = silent_controller();
  h.stream("exo/actuator_command", true);
  h.run_ms(10);
  test::drain(h.sup);
  ResetResult r = h.sup.request_reset("", "restarted", h.now);
  EXPECT_FALSE(r.accepted);
  EXPECT_STREQ(r.reason, "operator name is empty");
  r = h.sup.request_reset("alice", "", h.now);
  EXPECT_FALSE(r.accepted);
  EXPECT_STREQ(r.reason, "reason is empty");
  r = h.sup.request_reset("  ", " \t", h.now);
  EXPECT_FALSE(r.accepted);
  EXPECT_EQ(h.sup.level(), Level::EStop);
  EXPECT_TRUE(h.sup.latched());
  const auto events = test::drain(h.sup);
  ASSERT_EQ(events.size(), 3u);
  EXPECT_STREQ(events[0].cause, "reset refused: operator name is empty");
  EXPECT_STREQ(events[0].source, "(no operator)");
  EXPECT_STREQ(events[1].cause, "reset refused: reason is empty");
  EXPECT_STREQ(events[1].source, "alice");
}

TEST(SafetyLatch, ResetAcceptedAfterTheCauseClears) {
  Harness h = silent_controller();
  h.stream("exo/actuator_command", true);
  h.run_ms(150);  // past the 100 ms hold of the deadline-miss warning
  test::drain(h.sup);
  const ResetResult r = h.sup.request_reset("alice", "controller restarted", h.now);
  EXPECT_TRUE(r.accepted) << r.reason;
  EXPECT_EQ(h.sup.level(), Level::Ok);
  EXPECT_FALSE(h.sup.latched());
  EXPECT_STREQ(h.sup.cause(), "");
  const auto events = test::drain(h.sup);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].from, Level::EStop);
  EXPECT_EQ(events[0].to, Level::Ok);
  EXPECT_STREQ(events[0].cause, "reset accepted");
  EXPECT_STREQ(events[0].source, "alice");
  EXPECT_STREQ(events[0].detail, "controller restarted");
  // And it runs on normally afterwards.
  h.run_ms(500);
  EXPECT_EQ(h.sup.level(), Level::Ok);
}

TEST(SafetyLatch, ResetReturnsToTheLevelOfActiveWarnings) {
  Harness h = silent_controller();
  h.stream("exo/actuator_command", true);
  h.joint.knee_angle_rad = deg_to_rad(119.0);  // a warning cause that persists
  h.run_ms(200);  // the deadline-miss warning's 100 ms hold has run out, the knee's has not
  const ResetResult r = h.sup.request_reset("alice", "ok", h.now);
  EXPECT_TRUE(r.accepted) << r.reason;
  EXPECT_EQ(h.sup.level(), Level::Warning);
  EXPECT_STREQ(h.sup.cause(), "exo/joint_state.knee_angle_rad outside soft range");
  EXPECT_FALSE(h.sup.latched());
}

TEST(SafetyLatch, OperatorEStopLatchesAndIsRecordedEvenWhenStopped) {
  Harness h;
  h.run_until(ms(10));
  h.sup.request_estop("exoctl", "wearer pressed the button", h.now);
  EXPECT_EQ(h.sup.level(), Level::EStop);
  EXPECT_TRUE(h.sup.latched());
  EXPECT_STREQ(h.sup.cause(), "e-stop requested: wearer pressed the button");
  EXPECT_STREQ(h.sup.cause_source(), "exoctl");
  h.sup.request_estop("dashboard", "again", h.now + 5);
  EXPECT_STREQ(h.sup.cause_source(), "exoctl");  // the first cause of the latch is kept
  const auto events = test::drain(h.sup);
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[1].from, Level::EStop);
  EXPECT_EQ(events[1].to, Level::EStop);
  EXPECT_STREQ(events[1].source, "dashboard");
  h.run_ms(1000);
  EXPECT_EQ(h.sup.level(), Level::EStop);
  EXPECT_TRUE(h.sup.request_reset("alice", "wearer fine", h.now).accepted);
  EXPECT_EQ(h.sup.level(), Level::Ok);
}

TEST(SafetyLatch, ControlledStopIsLatchedByDefault) {
  Harness h;
  h.run_until(ms(10));
  h.joint.spring_torque_nm = 85.0;
  h.step();
  ASSERT_EQ(h.sup.level(), Level::ControlledStop);
  h.joint.spring_torque_nm = 0.0;
  h.run_ms(2000);
  EXPECT_EQ(h.sup.level(), Level::ControlledStop);
  EXPECT_TRUE(h.sup.latched());
  EXPECT_TRUE(h.sup.request_reset("alice", "spring checked", h.now).accepted);
  EXPECT_EQ(h.sup.level(), Level::Ok);
}

TEST(SafetyLatch, ControlledStopRefusesResetWhileItPersists) {
  Harness h;
  h.run_until(ms(10));
  h.joint.spring_torque_nm = -85.0;
  h.run_ms(3);
  const ResetResult r = h.sup.request_reset("alice", "x", h.now);
  EXPECT_FALSE(r.accepted);
  EXPECT_STREQ(r.reason, "exo/joint_state.spring_torque_nm still above stop limit");
}

TEST(SafetyLatch, ControlledStopClearsAfterHoldWhenPolicySaysSo) {
  Policy p = test::stack_policy();
  p.controlled_stop_requires_reset = false;
  Harness h(p);
  h.run_until(ms(10));
  h.joint.spring_torque_nm = 85.0;
  h.step();  // 11 ms
  ASSERT_EQ(h.sup.level(), Level::ControlledStop);
  EXPECT_FALSE(h.sup.latched());
  h.joint.spring_torque_nm = 0.0;
  h.step();  // 12 ms: cause gone, 500 ms hold starts
  h.run_until(ms(511));
  EXPECT_EQ(h.sup.level(), Level::ControlledStop);
  h.step();  // 512 ms
  EXPECT_EQ(h.sup.level(), Level::Ok);
}

TEST(SafetyLatch, EStopStaysLatchedEvenWhenControlledStopIsNot) {
  Policy p = test::stack_policy();
  p.controlled_stop_requires_reset = false;
  Harness h(p);
  h.run_until(ms(10));
  h.joint.spring_torque_nm = 95.0;
  h.step();
  h.joint.spring_torque_nm = 0.0;
  h.run_ms(2000);
  EXPECT_EQ(h.sup.level(), Level::EStop);
}

TEST(SafetyLatch, InvalidPolicyStartsInEStopThatCannotBeReset) {
  Policy p = test::stack_policy();
  p.streams[0].producer.clear();
  Supervisor s(p);
  EXPECT_EQ(s.level(), Level::EStop);
  EXPECT_STREQ(s.cause(), "safety policy invalid");
  EXPECT_TRUE(test::contains(s.cause_detail(), "streams[0].producer")) << s.cause_detail();
  EXPECT_FALSE(s.request_reset("alice", "please", ms(1)).accepted);
}

}  // namespace
}  // namespace exo::safety
