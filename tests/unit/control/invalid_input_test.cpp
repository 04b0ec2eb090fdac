// Invalid inputs give status InputInvalid and a safe output: motor torque off (mode Off), zero
// torque, finite reference. Never NaN.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "exo/control/controller.hpp"

using namespace exo::control;

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

void expect_safe(const ControllerOutput& out) {
  EXPECT_EQ(out.status, Status::InputInvalid);
  EXPECT_NE(out.flags & kFlagInputInvalid, 0u);
  EXPECT_FALSE(out.motor_on);
  EXPECT_EQ(out.mode, Mode::Off);
  EXPECT_EQ(out.torque_ref_nm, 0.0);
  EXPECT_TRUE(std::isfinite(out.reference_angle_rad));
  EXPECT_EQ(out.reference_velocity_rad_s, 0.0);
}

// Controller that has been in Admittance for a while around 0.6 rad.
struct Running {
  Controller ctl{ControllerParams{}};
  ControllerState st = ctl.initial_state();
  ControllerOutput last;
  Running() {
    for (int k = 0; k < 200; ++k) last = ctl.step({Mode::Admittance, 5.0, true, 0.6, 0.0}, st);
  }
};
}  // namespace

TEST(InvalidInput, NonFiniteHumanTorqueInAdmittance) {
  for (double tau : {kNaN, kInf, -kInf}) {
    Running r;
    expect_safe(r.ctl.step({Mode::Admittance, tau, true, 0.6, 0.0}, r.st));
  }
}

TEST(InvalidInput, EstimateFlaggedInvalidInAdmittance) {
  Running r;
  const ControllerOutput out = r.ctl.step({Mode::Admittance, 5.0, false, 0.6, 0.0}, r.st);
  expect_safe(out);
  EXPECT_DOUBLE_EQ(out.reference_angle_rad, 0.6);
}

TEST(InvalidInput, NonFiniteAngleOrVelocityInAnyMode) {
  for (Mode m : {Mode::Off, Mode::Transparent, Mode::Admittance}) {
    Running r;
    ControllerOutput out = r.ctl.step({m, 5.0, true, kNaN, 0.0}, r.st);
    expect_safe(out);
    EXPECT_DOUBLE_EQ(out.reference_angle_rad, r.last.reference_angle_rad);  // last finite one
    out = r.ctl.step({m, 5.0, true, 0.6, kInf}, r.st);
    expect_safe(out);
    EXPECT_DOUBLE_EQ(out.reference_angle_rad, 0.6);
  }
}

TEST(InvalidInput, UnknownModeValue) {
  Running r;
  expect_safe(r.ctl.step({static_cast<Mode>(7), 5.0, true, 0.6, 0.0}, r.st));
}

TEST(InvalidInput, TransparentDoesNotNeedTheEstimate) {
  Running r;
  const ControllerOutput out = r.ctl.step({Mode::Transparent, kNaN, false, 0.6, 0.0}, r.st);
  EXPECT_EQ(out.status, Status::Ok);
  EXPECT_TRUE(out.motor_on);
  EXPECT_EQ(out.torque_ref_nm, 0.0);
}

TEST(InvalidInput, RecoveryReEntersBumplessly) {
  Running r;
  r.ctl.step({Mode::Admittance, kNaN, true, 0.6, 0.0}, r.st);
  const ControllerOutput out = r.ctl.step({Mode::Admittance, 5.0, true, 0.8, 0.1}, r.st);
  EXPECT_EQ(out.status, Status::Ok);
  EXPECT_EQ(out.torque_ref_nm, 0.0);
  EXPECT_DOUBLE_EQ(out.reference_angle_rad, 0.8);
}

// Randomised: whatever arrives, the output is finite, within the torque limit, and motor-off
// whenever the status is InputInvalid.
TEST(InvalidInput, RandomisedInputsNeverProduceNaN) {
  for (ReferenceForm form : {ReferenceForm::Absolute, ReferenceForm::OffsetFromMeasured}) {
    ControllerParams p;
    p.admittance.form = form;
    p.gravity_ff = true;
    p.gravity_moment_nm = 8.0;
    const Controller ctl(p);
    ControllerState st = ctl.initial_state();
    std::mt19937 rng(42);
    std::uniform_int_distribution<int> pick(0, 9);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    auto value = [&](double scale) {
      switch (pick(rng)) {
        case 0:
          return kNaN;
        case 1:
          return pick(rng) < 5 ? kInf : -kInf;
        case 2:
          return u(rng) * 1e300;
        case 3:
          return std::numeric_limits<double>::denorm_min();
        default:
          return u(rng) * scale;
      }
    };
    int invalid = 0;
    for (int k = 0; k < 20000; ++k) {
      const int mode_pick = pick(rng);
      const Mode mode = mode_pick < 2   ? Mode::Off
                        : mode_pick < 4 ? Mode::Transparent
                        : mode_pick < 9 ? Mode::Admittance
                                        : static_cast<Mode>(3 + pick(rng));
      const ControllerInput in{mode, value(80.0), pick(rng) != 0, value(2.5), value(10.0)};
      const ControllerOutput out = ctl.step(in, st);
      ASSERT_TRUE(std::isfinite(out.torque_ref_nm)) << k;
      ASSERT_TRUE(std::isfinite(out.reference_angle_rad)) << k;
      ASSERT_TRUE(std::isfinite(out.reference_velocity_rad_s)) << k;
      ASSERT_LE(std::abs(out.torque_ref_nm), p.max_torque_nm) << k;
      if (out.status == Status::InputInvalid) {
        ++invalid;
        ASSERT_FALSE(out.motor_on);
        ASSERT_EQ(out.torque_ref_nm, 0.0);
      }
      if (out.mode == Mode::Admittance) {
        ASSERT_GE(out.reference_angle_rad, p.rom_min_rad);
        ASSERT_LE(out.reference_angle_rad, p.rom_max_rad);
      }
    }
    EXPECT_GT(invalid, 1000);
  }
}
