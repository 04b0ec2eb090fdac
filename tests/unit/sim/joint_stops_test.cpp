// Mechanical stops at 0 and 120 deg (Chen Sec. II-A) as stiff one-sided spring-dampers.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "plant_test_util.hpp"

namespace exo::sim {
namespace {

using test::kDeg;

constexpr double kEps = 1.0 * kDeg;

struct Extremes {
  double min_q = 1e9, max_q = -1e9;
  bool flex_flag = false, ext_flag = false;
  PlantOutput last{};
};

Extremes push(double human_torque, double exo_torque, double start_rad, double start_vel) {
  PlantParams p;
  p.wearer.mode = WearerMode::ConstantTorque;
  p.wearer.constant_torque_nm = human_torque;
  const Plant plant(p);
  PlantState s = plant.initial_state_at(start_rad, start_vel);
  Extremes e;
  for (int k = 0; k < 2000; ++k) {
    e.last = plant.step(PlantInput{MotorMode::Torque, exo_torque}, s);
    e.min_q = std::min(e.min_q, e.last.knee_angle_rad);
    e.max_q = std::max(e.max_q, e.last.knee_angle_rad);
    e.flex_flag |= e.last.on_flexion_stop;
    e.ext_flag |= e.last.on_extension_stop;
  }
  return e;
}

TEST(JointStops, LargeFlexionTorqueStaysBelow120DegPlusEps) {
  const Extremes e = push(100.0, 80.0, 60.0 * kDeg, 0.0);
  EXPECT_LE(e.max_q, 120.0 * kDeg + kEps);
  EXPECT_GT(e.last.knee_angle_rad, 120.0 * kDeg);  // resting on the stop
  EXPECT_TRUE(e.last.on_flexion_stop);
  EXPECT_FALSE(e.ext_flag);
}

TEST(JointStops, LargeExtensionTorqueStaysAboveZeroMinusEps) {
  const Extremes e = push(-100.0, -80.0, 60.0 * kDeg, 0.0);
  EXPECT_GE(e.min_q, -kEps);
  EXPECT_TRUE(e.last.on_extension_stop);
  EXPECT_FALSE(e.flex_flag);
}

TEST(JointStops, FastImpactIsContained) {
  // 10 rad/s into either stop (faster than any gait), full human and exo torque behind it.
  const Extremes f = push(100.0, 80.0, 100.0 * kDeg, 10.0);
  EXPECT_LE(f.max_q, 120.0 * kDeg + kEps);
  const Extremes x = push(-100.0, -80.0, 20.0 * kDeg, -10.0);
  EXPECT_GE(x.min_q, -kEps);
}

TEST(JointStops, NoFlagsInMidRange) {
  PlantParams p;
  p.wearer.mode = WearerMode::Hold;
  p.wearer.hold_angle_rad = 60.0 * kDeg;
  const Plant plant(p);
  PlantState s = plant.initial_state();
  for (int k = 0; k < 1000; ++k) {
    const PlantOutput o = plant.step(PlantInput{MotorMode::Torque, 10.0}, s);
    ASSERT_FALSE(o.on_flexion_stop || o.on_extension_stop);
  }
}

}  // namespace
}  // namespace exo::sim
