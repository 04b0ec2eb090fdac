// Modes Off / Transparent / Admittance and bumpless switching.
#include <gtest/gtest.h>

#include <cmath>

#include "exo/control/controller.hpp"

using namespace exo::control;

namespace {
ControllerInput input(Mode m, double tau, double angle, double velocity) {
  return ControllerInput{m, tau, true, angle, velocity};
}
}  // namespace

TEST(Modes, OffIsMotorOffZeroTorque) {
  const Controller ctl(ControllerParams{});
  ControllerState st = ctl.initial_state();
  const ControllerOutput out = ctl.step(input(Mode::Off, 20.0, 0.7, 0.1), st);
  EXPECT_FALSE(out.motor_on);
  EXPECT_EQ(out.torque_ref_nm, 0.0);
  EXPECT_EQ(out.mode, Mode::Off);
  EXPECT_EQ(out.status, Status::Ok);
  EXPECT_DOUBLE_EQ(out.reference_angle_rad, 0.7);  // follows the measured angle
}

TEST(Modes, TransparentIsMotorOnZeroTorque) {
  const Controller ctl(ControllerParams{});
  ControllerState st = ctl.initial_state();
  for (int k = 0; k < 100; ++k) {
    const ControllerOutput out = ctl.step(input(Mode::Transparent, 20.0, 0.7 + 0.001 * k, 1.0), st);
    EXPECT_TRUE(out.motor_on);
    EXPECT_EQ(out.torque_ref_nm, 0.0);
    EXPECT_EQ(out.mode, Mode::Transparent);
    EXPECT_DOUBLE_EQ(out.reference_angle_rad, 0.7 + 0.001 * k);
    EXPECT_DOUBLE_EQ(out.reference_velocity_rad_s, 1.0);
  }
}

TEST(Modes, EnteringAdmittanceIsBumpless) {
  for (Mode from : {Mode::Off, Mode::Transparent}) {
    for (ReferenceForm form : {ReferenceForm::Absolute, ReferenceForm::OffsetFromMeasured}) {
      ControllerParams p;
      p.admittance.form = form;
      const Controller ctl(p);
      ControllerState st = ctl.initial_state();
      for (int k = 0; k < 50; ++k) ctl.step(input(from, 0.0, 1.0, 0.3), st);
      // Switch with a large human torque and a moving knee: first step is exactly torque-free.
      ControllerOutput out = ctl.step(input(Mode::Admittance, 25.0, 1.0, 0.3), st);
      EXPECT_EQ(out.torque_ref_nm, 0.0);
      EXPECT_DOUBLE_EQ(out.reference_angle_rad, 1.0);
      EXPECT_DOUBLE_EQ(out.reference_velocity_rad_s, 0.3);
      EXPECT_TRUE(out.motor_on);
      // And the torque then grows smoothly (one period: tiny).
      out = ctl.step(input(Mode::Admittance, 25.0, 1.0003, 0.3), st);
      EXPECT_LT(std::abs(out.torque_ref_nm), 0.1);
    }
  }
}

TEST(Modes, ReEnteringAdmittanceResetsToCurrentAngle) {
  const Controller ctl(ControllerParams{});
  ControllerState st = ctl.initial_state();
  ControllerOutput out;
  // 30 N m pulls the reference from 0.3 rad towards 30 / 60 = 0.5 rad.
  for (int k = 0; k < 1000; ++k) out = ctl.step(input(Mode::Admittance, 30.0, 0.3, 0.0), st);
  EXPECT_GT(out.reference_angle_rad, 0.35);  // the admittance moved away from the knee
  // Staying in Admittance does not reset.
  out = ctl.step(input(Mode::Admittance, 30.0, 0.3, 0.0), st);
  EXPECT_GT(out.reference_angle_rad, 0.35);
  ctl.step(input(Mode::Transparent, 10.0, 0.9, -0.2), st);
  out = ctl.step(input(Mode::Admittance, 10.0, 0.9, -0.2), st);
  EXPECT_DOUBLE_EQ(out.reference_angle_rad, 0.9);
  EXPECT_DOUBLE_EQ(out.reference_velocity_rad_s, -0.2);
  EXPECT_EQ(out.torque_ref_nm, 0.0);
}

TEST(Modes, NamesAndDefaultMode) {
  EXPECT_EQ(to_string(Mode::Off), "off");
  EXPECT_EQ(to_string(Mode::Transparent), "transparent");
  EXPECT_EQ(to_string(Mode::Admittance), "admittance");
  EXPECT_EQ(to_string(Status::InputInvalid), "input_invalid");
  EXPECT_EQ(ControllerParams{}.default_mode, Mode::Off);
  EXPECT_EQ(static_cast<int>(Mode::Off), 0);
  EXPECT_EQ(static_cast<int>(Mode::Transparent), 1);
  EXPECT_EQ(static_cast<int>(Mode::Admittance), 2);
}
