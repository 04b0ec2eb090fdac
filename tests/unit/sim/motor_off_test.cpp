// Motor Off = torque off, backdrivable: the rotor is driven only by the spring, so the spring
// unloads and the wearer moves the leg freely.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "plant_test_util.hpp"

namespace exo::sim {
namespace {

using test::kDeg;

TEST(MotorOff, LoadedSpringDecaysTowardsZero) {
  PlantParams p;
  p.wearer.mode = WearerMode::Hold;
  const Plant plant(p);
  PlantState s = plant.initial_state();
  PlantOutput o = test::run(plant, s, PlantInput{MotorMode::Torque, 30.0}, 500);
  ASSERT_NEAR(o.spring_torque_nm, 30.0, 0.1);
  o = test::run(plant, s, PlantInput{MotorMode::Off, 0.0}, 500);
  EXPECT_LT(std::abs(o.spring_torque_nm), 0.5);
  o = test::run(plant, s, PlantInput{MotorMode::Off, 50.0}, 1000);  // reference ignored when Off
  EXPECT_LT(std::abs(o.spring_torque_nm), 0.02);
  EXPECT_NEAR(o.motor_torque_nm, 0.0, 1e-12);
}

TEST(MotorOff, ReferenceIsIgnoredWhenOff) {
  PlantParams p;
  p.wearer.mode = WearerMode::Hold;
  const Plant plant(p);
  PlantState s = plant.initial_state();
  const PlantOutput o = test::run(plant, s, PlantInput{MotorMode::Off, 60.0}, 1000);
  EXPECT_LT(std::abs(o.spring_torque_nm), 0.01);
}

TEST(MotorOff, WearerSwingsTheLegWithSmallSpringTorque) {
  PlantParams p;  // Gait, 1 km/h
  const Plant plant(p);
  PlantState s = plant.initial_state();
  std::vector<double> spring;
  double max_abs = 0.0, max_rotor_speed = 0.0;
  const int n = static_cast<int>(std::lround(2.0 * p.gait.cycle_duration_s() / p.dt_s));
  for (int k = 0; k < n; ++k) {
    const PlantOutput o = plant.step(PlantInput{MotorMode::Off, 0.0}, s);
    spring.push_back(o.spring_torque_nm);
    max_abs = std::max(max_abs, std::abs(o.spring_torque_nm));
    max_rotor_speed = std::max(max_rotor_speed, std::abs(o.motor_velocity_rad_s));
  }
  EXPECT_LT(test::rms(spring), 1.5);  // drag of the backdriven rotor only
  EXPECT_LT(max_abs, 4.0);
  EXPECT_GT(max_rotor_speed, 1.5);  // the rotor is dragged along by the leg
}

}  // namespace
}  // namespace exo::sim
