// Command sanity: |torque_ref| above the limit is an e-stop; a reset is refused while the
// controller still commands motor on during the e-stop (policy setting).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "safety_test_support.hpp"

namespace exo::safety {
namespace {

using test::Harness;
using test::ms;

constexpr double kInf = std::numeric_limits<double>::infinity();

Level level_for_torque_ref(double t) {
  Harness h;
  h.run_until(ms(10));
  h.torque_ref_nm = t;
  h.motor_on = true;
  h.step();
  return h.sup.level();
}

TEST(SafetyCommandSanity, TorqueReferenceLimitAtTheEdge) {
  EXPECT_EQ(level_for_torque_ref(80.0), Level::Ok);
  EXPECT_EQ(level_for_torque_ref(-80.0), Level::Ok);
  EXPECT_EQ(level_for_torque_ref(std::nextafter(80.0, kInf)), Level::EStop);
  EXPECT_EQ(level_for_torque_ref(std::nextafter(-80.0, -kInf)), Level::EStop);
}

TEST(SafetyCommandSanity, OverLimitNamesTheController) {
  Harness h;
  h.run_until(ms(10));
  h.torque_ref_nm = 120.0;
  h.step();
  EXPECT_EQ(h.sup.level(), Level::EStop);
  EXPECT_STREQ(h.sup.cause(), "torque reference above limit");
  EXPECT_STREQ(h.sup.cause_source(), "controller");
  EXPECT_TRUE(test::contains(h.sup.cause_detail(), "120.0 Nm")) << h.sup.cause_detail();
}

TEST(SafetyCommandSanity, ResetRefusedWhileControllerStillCommandsMotorOn) {
  Harness h;
  h.motor_on = true;
  h.torque_ref_nm = 10.0;
  h.run_until(ms(10));
  h.sup.request_estop("dashboard", "wearer asked to stop", h.now);
  h.step();
  auto r = h.sup.request_reset("alice", "wearer ready", h.now);
  EXPECT_FALSE(r.accepted);
  EXPECT_STREQ(r.reason, "exo/actuator_command from controller still commands motor on");
  h.motor_on = false;
  h.step();
  r = h.sup.request_reset("alice", "wearer ready", h.now);
  EXPECT_TRUE(r.accepted) << r.reason;
  EXPECT_EQ(h.sup.level(), Level::Ok);
}

TEST(SafetyCommandSanity, MotorOnInterlockIsAPolicySetting) {
  Policy p = test::stack_policy();
  p.command.refuse_reset_while_motor_on = false;
  Harness h(p);
  h.motor_on = true;
  h.run_until(ms(10));
  h.sup.request_estop("dashboard", "test", h.now);
  EXPECT_TRUE(h.sup.request_reset("alice", "wearer ready", h.now).accepted);
}

}  // namespace
}  // namespace exo::safety
