// SEA (Karavas Table I: K_S = 200 Nm/rad, 11 deg deflection, 80 Nm elastic torque) with the leg
// held by the wearer: spring torque converges to the reference, saturates at 80 Nm, deflection
// stays at 11 deg (+ the stop's small penetration).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "plant_test_util.hpp"

namespace exo::sim {
namespace {

using test::kDeg;

Plant held_leg_plant() {
  PlantParams p;
  p.wearer.mode = WearerMode::Hold;
  p.wearer.hold_angle_rad = 45.0 * kDeg;
  return Plant(p);
}

struct HoldRun {
  PlantOutput last{};
  double max_abs_deflection_rad = 0.0;
  bool any_deflection_limited = false;
  bool any_torque_limited = false;
};

HoldRun hold_with_reference(const Plant& plant, double torque_ref, int steps) {
  PlantState s = plant.initial_state();
  HoldRun r;
  for (int k = 0; k < steps; ++k) {
    r.last = plant.step(PlantInput{MotorMode::Torque, torque_ref}, s);
    r.max_abs_deflection_rad =
        std::max(r.max_abs_deflection_rad, std::abs(r.last.spring_deflection_rad));
    r.any_deflection_limited |= r.last.deflection_limited;
    r.any_torque_limited |= r.last.torque_limited;
  }
  return r;
}

TEST(SeaSteadyState, LinearRangeConvergesToReference) {
  const Plant plant = held_leg_plant();
  for (double ref : {-30.0, -10.0, 5.0, 20.0, 35.0}) {
    const HoldRun r = hold_with_reference(plant, ref, 1000);
    EXPECT_NEAR(r.last.spring_torque_nm, ref, 0.05) << "ref " << ref;
    EXPECT_NEAR(r.last.spring_deflection_rad, ref / 200.0, 0.05 / 200.0);  // tau_s = K_S * delta
    EXPECT_FALSE(r.any_deflection_limited);
    EXPECT_FALSE(r.any_torque_limited);
    EXPECT_EQ(r.last.status, StepStatus::Ok);
  }
}

TEST(SeaSteadyState, ConvergesWithinTenthOfASecond) {
  const Plant plant = held_leg_plant();
  PlantState s = plant.initial_state();
  PlantOutput o{};
  for (int k = 0; k < 100; ++k) o = plant.step(PlantInput{MotorMode::Torque, 20.0}, s);
  EXPECT_NEAR(o.spring_torque_nm, 20.0, 1.0);  // ~10 Hz torque loop
}

TEST(SeaSteadyState, BeyondElevenDegreesTheSpringBottomsOutButTorqueStillTracks) {
  // 200 Nm/rad * 11 deg = 38.4 Nm: above it the torque goes through the deflection stop.
  const Plant plant = held_leg_plant();
  for (double ref : {-70.0, 50.0, 79.0}) {
    const HoldRun r = hold_with_reference(plant, ref, 1000);
    EXPECT_NEAR(r.last.spring_torque_nm, ref, 0.05) << "ref " << ref;
    EXPECT_TRUE(r.last.deflection_limited);
    EXPECT_FALSE(r.last.torque_limited);
    EXPECT_LE(r.max_abs_deflection_rad, 11.0 * kDeg + 0.25 * kDeg);
    EXPECT_GE(std::abs(r.last.spring_deflection_rad), 11.0 * kDeg);
  }
}

TEST(SeaSteadyState, AboveEightyNmSaturatesAndFlags) {
  const Plant plant = held_leg_plant();
  for (double ref : {-500.0, -120.0, 81.0, 120.0, 1e6}) {
    const HoldRun r = hold_with_reference(plant, ref, 1000);
    EXPECT_NEAR(r.last.spring_torque_nm, std::copysign(80.0, ref), 0.05) << "ref " << ref;
    EXPECT_TRUE(r.last.torque_limited);
    EXPECT_TRUE(r.last.deflection_limited);
    EXPECT_LE(r.max_abs_deflection_rad, 11.0 * kDeg + 0.25 * kDeg);
  }
}

TEST(SeaSteadyState, StaticSpringCharacteristic) {
  const Plant plant = held_leg_plant();
  EXPECT_NEAR(plant.spring_torque_nm(0.1), 20.0, 1e-12);  // Karavas eq. 1, K_S = 200 Nm/rad
  EXPECT_NEAR(plant.spring_torque_nm(-0.1), -20.0, 1e-12);
  // 12 deg: 200 * 12 deg + 2e4 * (12 - 11) deg on the deflection stop.
  EXPECT_NEAR(plant.spring_torque_nm(12.0 * kDeg), 200.0 * 12.0 * kDeg + 2.0e4 * 1.0 * kDeg, 1e-9);
}

TEST(SeaSteadyState, NoFlagsAtZeroReference) {
  const Plant plant = held_leg_plant();
  const HoldRun r = hold_with_reference(plant, 0.0, 500);
  EXPECT_NEAR(r.last.spring_torque_nm, 0.0, 0.05);
  EXPECT_FALSE(r.any_torque_limited || r.any_deflection_limited);
}

}  // namespace
}  // namespace exo::sim
