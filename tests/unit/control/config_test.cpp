// ControllerParams from key/value configuration.
#include <gtest/gtest.h>

#include <algorithm>
#include <numbers>

#include "exo/control/controller.hpp"

using namespace exo::control;

namespace {
bool mentions(const std::vector<std::string>& errors, const std::string& word) {
  return std::any_of(errors.begin(), errors.end(),
                     [&](const std::string& e) { return e.find(word) != std::string::npos; });
}
}  // namespace

TEST(ControlConfig, AllKeysParseWithUnits) {
  std::vector<std::string> errors;
  const auto p = params_from_config({{"mass", "8"},
                                     {"damping", "30"},
                                     {"stiffness", "50"},
                                     {"equilibrium_deg", "45"},
                                     {"kp", "120"},
                                     {"kd", " 12.5 "},
                                     {"max_torque_nm", "40"},
                                     {"dt_s", "0.002"},
                                     {"rom_max_deg", "110"},
                                     {"gravity_ff", "true"},
                                     {"gravity_moment_nm", "7.5"},
                                     {"thigh_angle_deg", "90"},
                                     {"mode", "admittance"}},
                                    errors);
  ASSERT_TRUE(p) << (errors.empty() ? "" : errors.front());
  EXPECT_DOUBLE_EQ(p->admittance.mass, 8.0);
  EXPECT_DOUBLE_EQ(p->admittance.damping, 30.0);
  EXPECT_DOUBLE_EQ(p->admittance.stiffness, 50.0);
  EXPECT_NEAR(p->admittance.equilibrium_rad, std::numbers::pi / 4.0, 1e-15);
  EXPECT_DOUBLE_EQ(p->kp_nm_per_rad, 120.0);
  EXPECT_DOUBLE_EQ(p->kd_nm_s_per_rad, 12.5);
  EXPECT_DOUBLE_EQ(p->max_torque_nm, 40.0);
  EXPECT_DOUBLE_EQ(p->dt_s, 0.002);
  EXPECT_NEAR(p->rom_max_rad, 110.0 * std::numbers::pi / 180.0, 1e-15);
  EXPECT_TRUE(p->gravity_ff);
  EXPECT_NEAR(p->thigh_angle_rad, std::numbers::pi / 2.0, 1e-15);
  EXPECT_EQ(p->default_mode, Mode::Admittance);
  EXPECT_EQ(p->admittance.form, ReferenceForm::Absolute);
}

TEST(ControlConfig, EmptyGivesDefaults) {
  std::vector<std::string> errors;
  const auto p = params_from_config({}, errors);
  ASSERT_TRUE(p);
  EXPECT_DOUBLE_EQ(p->admittance.mass, 10.0);
  EXPECT_EQ(p->default_mode, Mode::Off);
}

TEST(ControlConfig, UnknownKeyIsNamed) {
  std::vector<std::string> errors;
  EXPECT_FALSE(params_from_config({{"inertia", "10"}}, errors));
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_TRUE(mentions(errors, "inertia"));
}

TEST(ControlConfig, BadNumbersAndModesAreErrors) {
  std::vector<std::string> errors;
  EXPECT_FALSE(params_from_config(
      {{"kp", "fast"}, {"kd", "1e"}, {"mass", "inf"}, {"mode", "assist"}, {"gravity_ff", "yes"}},
      errors));
  EXPECT_EQ(errors.size(), 5u);
  for (const char* k : {"kp", "kd", "mass", "mode", "gravity_ff"})
    EXPECT_TRUE(mentions(errors, k)) << k;
}

TEST(ControlConfig, ValidationProblemsAreReported) {
  std::vector<std::string> errors;
  EXPECT_FALSE(params_from_config({{"mass", "0"}, {"max_torque_nm", "-1"}}, errors));
  EXPECT_TRUE(mentions(errors, "mass"));
  EXPECT_TRUE(mentions(errors, "max_torque_nm"));
  errors.clear();
  EXPECT_FALSE(
      params_from_config({{"reference_form", "offset"}, {"equilibrium_deg", "10"}}, errors));
  EXPECT_TRUE(mentions(errors, "equilibrium"));
  errors.clear();
  const auto p = params_from_config({{"reference_form", "offset"}}, errors);
  ASSERT_TRUE(p);
  EXPECT_EQ(p->admittance.form, ReferenceForm::OffsetFromMeasured);
}
