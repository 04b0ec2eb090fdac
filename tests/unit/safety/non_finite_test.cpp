// A non-finite field is an e-stop whose cause names the topic and the field; it never turns
// into NaN state.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "safety_test_support.hpp"

namespace exo::safety {
namespace {

using test::Harness;
using test::ms;

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

struct Case {
  const char* field;
  JointSample sample;
};

TEST(SafetyNonFinite, EachJointFieldIsEStopNamingTopicAndField) {
  const double good_angle = deg_to_rad(60.0);
  for (double bad : {kNan, kInf, -kInf}) {
    const Case cases[] = {{"knee_angle_rad", {bad, 0.0, 0.0}},
                          {"knee_velocity_rad_s", {good_angle, bad, 0.0}},
                          {"spring_torque_nm", {good_angle, 0.0, bad}}};
    for (const Case& c : cases) {
      Harness h;
      h.run_until(ms(10));
      test::drain(h.sup);
      h.joint = c.sample;
      h.step();
      EXPECT_EQ(h.sup.level(), Level::EStop) << c.field;
      EXPECT_EQ(std::string(h.sup.cause()), std::string("non-finite exo/joint_state.") + c.field);
      EXPECT_STREQ(h.sup.cause_source(), "exo-sim");
      const auto events = test::drain(h.sup);
      ASSERT_EQ(events.size(), 1u) << c.field;
      EXPECT_EQ(events[0].to, Level::EStop);
      EXPECT_TRUE(test::contains(events[0].detail, std::isnan(bad) ? "nan" : "inf")) << events[0].detail;
    }
  }
}

TEST(SafetyNonFinite, AllFieldsAtOnceAreThreeCauses) {
  Harness h;
  h.run_until(ms(10));
  test::drain(h.sup);
  h.joint = {kNan, kNan, kNan};
  h.step();
  EXPECT_EQ(h.sup.level(), Level::EStop);
  EXPECT_STREQ(h.sup.cause(), "non-finite exo/joint_state.knee_angle_rad");
  EXPECT_EQ(h.sup.active_cause_count(), 3);
  const auto events = test::drain(h.sup);
  ASSERT_EQ(events.size(), 3u);
  EXPECT_EQ(events[0].from, Level::Ok);
  EXPECT_EQ(events[1].from, Level::EStop);  // further causes at the same level are recorded too
  EXPECT_EQ(events[1].to, Level::EStop);
}

TEST(SafetyNonFinite, ResetRefusedUntilTheFieldIsFiniteAgain) {
  Harness h;
  h.run_until(ms(10));
  h.joint.knee_velocity_rad_s = kNan;
  h.run_ms(5);
  auto r = h.sup.request_reset("alice", "sensor glitch", h.now);
  EXPECT_FALSE(r.accepted);
  EXPECT_STREQ(r.reason, "exo/joint_state.knee_velocity_rad_s still non-finite");
  h.joint.knee_velocity_rad_s = 0.5;
  h.step();
  r = h.sup.request_reset("alice", "sensor glitch", h.now);
  EXPECT_TRUE(r.accepted) << r.reason;
  EXPECT_EQ(h.sup.level(), Level::Ok);
  // Range checks still work after the NaN.
  h.joint.knee_velocity_rad_s = 7.0;
  h.step();
  EXPECT_EQ(h.sup.level(), Level::Warning);
}

TEST(SafetyNonFinite, CommandTorqueIsEStopNamingTopicAndField) {
  for (double bad : {kNan, kInf, -kInf}) {
    for (bool motor_on : {false, true}) {
      Harness h;
      h.run_until(ms(10));
      h.torque_ref_nm = bad;
      h.motor_on = motor_on;
      h.step();
      EXPECT_EQ(h.sup.level(), Level::EStop);
      EXPECT_STREQ(h.sup.cause(), "non-finite exo/actuator_command.torque_ref_nm");
      EXPECT_STREQ(h.sup.cause_source(), "controller");
    }
  }
}

}  // namespace
}  // namespace exo::safety
