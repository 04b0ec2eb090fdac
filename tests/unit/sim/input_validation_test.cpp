// Parameter validation (every problem in words), non-finite inputs, randomized robustness.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

#include "plant_test_util.hpp"

namespace exo::sim {
namespace {

using test::kDeg;

bool mentions(const std::vector<std::string>& problems, const std::string& word) {
  for (const auto& p : problems)
    if (p.find(word) != std::string::npos) return true;
  return false;
}

TEST(Validate, DefaultsAreValid) {
  EXPECT_TRUE(validate(PlantParams{}).empty());
}

TEST(Validate, ListsEveryProblem) {
  PlantParams p;
  p.subject.body_mass_kg = -1.0;
  p.sea.spring_stiffness_nm_per_rad = 0.0;
  p.gait.speed_kmh = std::numeric_limits<double>::quiet_NaN();
  p.emg.band_high_hz = 600.0;  // above Nyquist at 1 kHz
  p.emg.amplitude_mv[2] = -1.0;
  p.dt_s = 1e-3;
  const auto problems = validate(p);
  EXPECT_GE(problems.size(), 5u);
  EXPECT_TRUE(mentions(problems, "subject.body_mass_kg"));
  EXPECT_TRUE(mentions(problems, "sea.spring_stiffness_nm_per_rad"));
  EXPECT_TRUE(mentions(problems, "gait.speed_kmh"));
  EXPECT_TRUE(mentions(problems, "emg band"));
  EXPECT_TRUE(mentions(problems, "emg.amplitude_mv[2]"));
  EXPECT_THROW(Plant{p}, std::invalid_argument);
}

TEST(Validate, RejectsTooFewSubstepsForTheStiffStops) {
  PlantParams p;
  p.substeps = 1;  // h = 1 ms: omega*h of the 2e4 Nm/rad deflection stop ~ 0.84
  const auto problems = validate(p);
  EXPECT_TRUE(mentions(problems, "sub-step"));
}

TEST(StepInput, NonFiniteReferenceIsTreatedAsTorqueOff) {
  PlantParams p;
  p.wearer.mode = WearerMode::Hold;
  const Plant plant(p);
  PlantState s = plant.initial_state();
  test::run(plant, s, PlantInput{MotorMode::Torque, 30.0}, 500);
  for (double bad :
       {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
        -std::numeric_limits<double>::infinity()}) {
    PlantState s2 = s;
    const PlantOutput first = plant.step(PlantInput{MotorMode::Torque, bad}, s2);
    EXPECT_TRUE(first.input_rejected);
    EXPECT_EQ(first.status, StepStatus::InputRejected);
    EXPECT_EQ(first.motor_torque_nm, 0.0);  // torque off
    const PlantOutput o = test::run(plant, s2, PlantInput{MotorMode::Torque, bad}, 1000);
    EXPECT_TRUE(std::isfinite(o.spring_torque_nm));
    EXPECT_LT(std::abs(o.spring_torque_nm), 0.05);  // behaved as Off: spring unloaded
  }
}

TEST(StepInput, UnknownModeIsRejected) {
  const Plant plant(PlantParams{});
  PlantState s = plant.initial_state();
  const PlantOutput o = plant.step(PlantInput{static_cast<MotorMode>(7), 10.0}, s);
  EXPECT_TRUE(o.input_rejected);
  const PlantOutput ok = plant.step(PlantInput{MotorMode::Torque, 10.0}, s);
  EXPECT_FALSE(ok.input_rejected);
  EXPECT_EQ(ok.status, StepStatus::Ok);
}

TEST(StepInput, RandomizedInputsNeverProduceNaNOrLeaveTheRange) {
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> torque(-1e4, 1e4);
  std::uniform_int_distribution<int> pick(0, 99);
  for (WearerMode mode : {WearerMode::Gait, WearerMode::Passive, WearerMode::ConstantTorque}) {
    PlantParams p;
    p.wearer.mode = mode;
    p.wearer.constant_torque_nm = 100.0;
    const Plant plant(p);
    PlantState s = plant.initial_state();
    PlantInput in{};
    for (int k = 0; k < 20000; ++k) {
      if (k % 50 == 0) {  // hold each random command for 50 ms
        const int r = pick(rng);
        in.mode = r < 45 ? MotorMode::Torque : r < 90 ? MotorMode::Off : static_cast<MotorMode>(r);
        in.torque_ref_nm = r % 13 == 0 ? std::numeric_limits<double>::quiet_NaN() : torque(rng);
      }
      const PlantOutput o = plant.step(in, s);
      ASSERT_EQ(o.status == StepStatus::NumericalFault, false);
      ASSERT_TRUE(std::isfinite(o.knee_angle_rad) && std::isfinite(o.knee_velocity_rad_s) &&
                  std::isfinite(o.spring_torque_nm) && std::isfinite(o.human_torque_nm) &&
                  std::isfinite(o.motor_angle_rad) && std::isfinite(o.motor_velocity_rad_s));
      ASSERT_GE(o.knee_angle_rad, -1.0 * kDeg);
      ASSERT_LE(o.knee_angle_rad, 121.0 * kDeg);
      ASSERT_LE(std::abs(o.spring_deflection_rad), 12.0 * kDeg);
      ASSERT_LE(std::abs(o.human_torque_nm), 100.0);
      for (std::size_t c = 0; c < o.emg_raw_mv.size(); ++c) {
        ASSERT_TRUE(std::isfinite(o.emg_raw_mv[c]));
        ASSERT_GE(o.activation[c], 0.0);
        ASSERT_LE(o.activation[c], 1.0);
      }
    }
  }
}

}  // namespace
}  // namespace exo::sim
