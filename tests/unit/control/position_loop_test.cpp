// Joint position loop tau_ref = Kp (th_ref - th) + Kd (thd_ref - thd) [+ gravity feed-forward],
// saturated to max_torque_nm.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "exo/control/controller.hpp"

using namespace exo::control;

namespace {

// State already in Admittance with a given reference (white box: skips the bumpless entry).
ControllerState in_admittance(double ref_rad, double ref_vel_rad_s) {
  ControllerState st;
  st.active_mode = Mode::Admittance;
  st.position_rad = ref_rad;
  st.velocity_rad_s = ref_vel_rad_s;
  return st;
}

ControllerOutput one_step(const ControllerParams& p, double ref, double ref_vel, double angle,
                          double velocity) {
  const Controller ctl(p);
  ControllerState st = in_admittance(ref, ref_vel);
  return ctl.step(ControllerInput{Mode::Admittance, 0.0, true, angle, velocity}, st);
}

}  // namespace

TEST(PositionLoop, DefaultsAreDocumentedValues) {
  const ControllerParams p;
  EXPECT_DOUBLE_EQ(p.kp_nm_per_rad, 150.0);
  EXPECT_DOUBLE_EQ(p.kd_nm_s_per_rad, 15.0);
  EXPECT_DOUBLE_EQ(p.max_torque_nm, 60.0);
  EXPECT_LT(p.max_torque_nm, 80.0);  // SEA elastic torque limit (Karavas Table I)
  EXPECT_FALSE(p.gravity_ff);
  EXPECT_DOUBLE_EQ(p.rom_max_rad, 120.0 * std::numbers::pi / 180.0);
}

TEST(PositionLoop, HandComputedTorque) {
  // 150 * (0.5 - 0.4) + 15 * (0.2 - (-0.1)) = 15 + 4.5 = 19.5 N m
  ControllerOutput out = one_step(ControllerParams{}, 0.5, 0.2, 0.4, -0.1);
  EXPECT_NEAR(out.torque_ref_nm, 19.5, 1e-12);
  EXPECT_EQ(out.status, Status::Ok);
  EXPECT_TRUE(out.motor_on);
  EXPECT_EQ(out.mode, Mode::Admittance);
  EXPECT_DOUBLE_EQ(out.reference_angle_rad, 0.5);
  EXPECT_DOUBLE_EQ(out.reference_velocity_rad_s, 0.2);

  ControllerParams p;
  p.kp_nm_per_rad = 80.0;
  p.kd_nm_s_per_rad = 4.0;
  // 80 * (1.0 - 1.1) + 4 * (-0.5 - 0.25) = -8 - 3 = -11 N m
  out = one_step(p, 1.0, -0.5, 1.1, 0.25);
  EXPECT_NEAR(out.torque_ref_nm, -11.0, 1e-12);
}

TEST(PositionLoop, SaturatesAtMaxTorque) {
  ControllerOutput out = one_step(ControllerParams{}, 1.0, 0.0, 0.2, 0.0);  // 120 N m
  EXPECT_DOUBLE_EQ(out.torque_ref_nm, 60.0);
  EXPECT_EQ(out.status, Status::TorqueSaturated);
  EXPECT_NE(out.flags & kFlagTorqueSaturated, 0u);
  out = one_step(ControllerParams{}, 0.1, 0.0, 1.0, 0.0);  // -135 N m
  EXPECT_DOUBLE_EQ(out.torque_ref_nm, -60.0);
  ControllerParams p;
  p.max_torque_nm = 25.0;
  out = one_step(p, 0.3, 0.0, 0.1, 0.0);  // 30 N m
  EXPECT_DOUBLE_EQ(out.torque_ref_nm, 25.0);
  out = one_step(p, 0.25, 0.0, 0.1, 0.0);  // 22.5 N m: inside
  EXPECT_NEAR(out.torque_ref_nm, 22.5, 1e-12);
  EXPECT_EQ(out.status, Status::Ok);
}

TEST(PositionLoop, GravityFeedForwardOffByDefaultAndHandComputedWhenOn) {
  EXPECT_DOUBLE_EQ(one_step(ControllerParams{}, 0.4, 0.0, 0.4, 0.0).torque_ref_nm, 0.0);
  ControllerParams p;
  p.gravity_ff = true;
  p.gravity_moment_nm = 10.0;
  p.thigh_angle_rad = std::numbers::pi / 2.0;  // seated: shank near horizontal at 0.4 rad
  // Gravity flexes the knee (+10 cos 0.4); the feed-forward cancels it: 10 sin(0.4 - pi/2).
  EXPECT_NEAR(one_step(p, 0.4, 0.0, 0.4, 0.0).torque_ref_nm, -10.0 * std::cos(0.4), 1e-12);
  p.thigh_angle_rad = 0.0;  // standing: flexed shank is pulled back to extension -> ff flexes
  EXPECT_NEAR(one_step(p, 1.0, 0.0, 1.0, 0.0).torque_ref_nm, 10.0 * std::sin(1.0), 1e-12);
}

// The defaults give a well-damped loop on a shank inertia of 0.3..0.5 kg m^2: a 0.2 rad
// reference step (admittance held at equilibrium by tau_h = K_d * 0.2) overshoots < 2 % and
// settles within 2 % in 0.4 s. With kd = 0 the same loop rings (shows the check can fail).
TEST(PositionLoop, WellDampedOnShankInertia) {
  auto simulate = [](double inertia, double kd, double& overshoot, double& late_error) {
    ControllerParams p;
    p.kd_nm_s_per_rad = kd;
    const Controller ctl(p);
    ControllerState st = in_admittance(0.2, 0.0);
    double th = 0.0, thd = 0.0;
    overshoot = 0.0;
    late_error = 0.0;
    for (int k = 0; k < 1000; ++k) {
      const ControllerOutput out =
          ctl.step(ControllerInput{Mode::Admittance, 60.0 * 0.2, true, th, thd}, st);
      EXPECT_NEAR(out.reference_angle_rad, 0.2, 1e-12);
      for (int sub = 0; sub < 10; ++sub) {  // plant J thdd = tau, torque held over 1 ms
        thd += out.torque_ref_nm / inertia * 1e-4;
        th += thd * 1e-4;
      }
      overshoot = std::max(overshoot, (th - 0.2) / 0.2);
      if (k >= 400) late_error = std::max(late_error, std::abs(th - 0.2) / 0.2);
    }
  };
  for (double inertia : {0.3, 0.4, 0.5}) {
    double overshoot = 0, late = 0;
    simulate(inertia, 15.0, overshoot, late);
    EXPECT_LT(overshoot, 0.02) << inertia;
    EXPECT_LT(late, 0.02) << inertia;
    simulate(inertia, 0.0, overshoot, late);
    EXPECT_GT(overshoot, 0.5) << inertia;
  }
}
