// Knee range of motion, knee velocity and spring torque limits at their edges: a value exactly
// at a limit is inside it, the next representable value beyond is outside.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "safety_test_support.hpp"

namespace exo::safety {
namespace {

using test::Harness;
using test::ms;

constexpr double kInf = std::numeric_limits<double>::infinity();
double above(double v) { return std::nextafter(v, kInf); }
double below(double v) { return std::nextafter(v, -kInf); }

// The level after one joint sample `s` on an otherwise healthy stack.
Level level_for(const JointSample& s, std::string* cause = nullptr, std::string* source = nullptr) {
  Harness h;
  h.run_until(ms(20));
  h.joint = s;
  h.step();
  if (cause != nullptr) *cause = h.sup.cause();
  if (source != nullptr) *source = h.sup.cause_source();
  return h.sup.level();
}

JointSample angle_deg(double a) { return {deg_to_rad(a), 0.0, 0.0}; }
JointSample angle_rad(double a) { return {a, 0.0, 0.0}; }
JointSample velocity(double v) { return {deg_to_rad(60.0), v, 0.0}; }
JointSample torque(double t) { return {deg_to_rad(60.0), 0.0, t}; }

TEST(SafetyJointLimits, KneeAngleSoftRangeWarnsJustBeyond) {
  EXPECT_EQ(level_for(angle_deg(2.0)), Level::Ok);
  EXPECT_EQ(level_for(angle_rad(below(deg_to_rad(2.0)))), Level::Warning);
  EXPECT_EQ(level_for(angle_deg(118.0)), Level::Ok);
  std::string cause;
  std::string source;
  EXPECT_EQ(level_for(angle_rad(above(deg_to_rad(118.0))), &cause, &source), Level::Warning);
  EXPECT_EQ(cause, "exo/joint_state.knee_angle_rad outside soft range");
  EXPECT_EQ(source, "exo-sim");
}

TEST(SafetyJointLimits, KneeAngleHardRangeEStopsJustBeyond) {
  EXPECT_EQ(level_for(angle_deg(-3.0)), Level::Warning);
  EXPECT_EQ(level_for(angle_rad(below(deg_to_rad(-3.0)))), Level::EStop);
  EXPECT_EQ(level_for(angle_deg(123.0)), Level::Warning);
  std::string cause;
  EXPECT_EQ(level_for(angle_rad(above(deg_to_rad(123.0))), &cause), Level::EStop);
  EXPECT_EQ(cause, "exo/joint_state.knee_angle_rad outside hard range");
  EXPECT_EQ(level_for(angle_deg(-90.0)), Level::EStop);
  EXPECT_EQ(level_for(angle_deg(0.0)), Level::Warning);  // at the mechanical stop: warn only
  EXPECT_EQ(level_for(angle_deg(120.0)), Level::Warning);
}

TEST(SafetyJointLimits, KneeVelocityLimitsBothDirections) {
  for (double sign : {1.0, -1.0}) {
    EXPECT_EQ(level_for(velocity(sign * 6.0)), Level::Ok);
    EXPECT_EQ(level_for(velocity(sign * above(6.0))), Level::Warning);
    EXPECT_EQ(level_for(velocity(sign * 10.0)), Level::Warning);
    EXPECT_EQ(level_for(velocity(sign * above(10.0))), Level::EStop);
  }
  std::string cause;
  level_for(velocity(-11.0), &cause);
  EXPECT_EQ(cause, "exo/joint_state.knee_velocity_rad_s above e-stop limit");
}

TEST(SafetyJointLimits, SpringTorqueLimitsBothDirections) {
  for (double sign : {1.0, -1.0}) {
    EXPECT_EQ(level_for(torque(sign * 70.0)), Level::Ok);
    EXPECT_EQ(level_for(torque(sign * above(70.0))), Level::Warning);
    EXPECT_EQ(level_for(torque(sign * 80.0)), Level::Warning);
    EXPECT_EQ(level_for(torque(sign * above(80.0))), Level::ControlledStop);
    EXPECT_EQ(level_for(torque(sign * 88.0)), Level::ControlledStop);
    EXPECT_EQ(level_for(torque(sign * above(88.0))), Level::EStop);
  }
  std::string cause;
  level_for(torque(85.0), &cause);
  EXPECT_EQ(cause, "exo/joint_state.spring_torque_nm above stop limit");
}

TEST(SafetyJointLimits, LimitsComeFromThePolicy) {
  Policy p = test::stack_policy();
  p.joint_state.knee_hard_max_deg = 100.0;
  p.joint_state.knee_soft_max_deg = 90.0;
  Harness h(p);
  h.run_until(ms(10));
  h.joint = angle_deg(95.0);
  h.step();
  EXPECT_EQ(h.sup.level(), Level::Warning);
  h.joint = angle_deg(101.0);
  h.step();
  EXPECT_EQ(h.sup.level(), Level::EStop);
  EXPECT_TRUE(test::contains(h.sup.cause_detail(), "101.00 deg")) << h.sup.cause_detail();
}

TEST(SafetyJointLimits, WarningClearsByItselfAfterHold) {
  Harness h;
  h.run_until(ms(10));
  h.joint = angle_deg(119.0);
  h.step();  // 11 ms
  ASSERT_EQ(h.sup.level(), Level::Warning);
  h.joint = angle_deg(100.0);
  h.step();  // 12 ms: back in range, hold starts
  h.run_until(ms(111));
  EXPECT_EQ(h.sup.level(), Level::Warning);
  h.step();  // 112 ms
  EXPECT_EQ(h.sup.level(), Level::Ok);
}

TEST(SafetyJointLimits, EscalationWithinOneCauseIsAnEventEachStep) {
  Harness h;
  h.run_until(ms(10));
  h.joint = torque(75.0);
  h.step();
  h.joint = torque(85.0);
  h.step();
  h.joint = torque(95.0);
  h.step();
  const auto events = test::drain(h.sup);
  ASSERT_EQ(events.size(), 3u);
  EXPECT_EQ(events[0].to, Level::Warning);
  EXPECT_EQ(events[1].to, Level::ControlledStop);
  EXPECT_EQ(events[2].to, Level::EStop);
  EXPECT_STREQ(events[2].cause, "exo/joint_state.spring_torque_nm above e-stop limit");
  EXPECT_TRUE(test::contains(events[2].detail, "95.0 Nm")) << events[2].detail;
}

}  // namespace
}  // namespace exo::safety
