// Gravity steady state: a constant human torque holds the leg where m g l_c sin(.) balances it
// (Karavas eq. 13 with tau_s = 0; Chen eq. 17 knee row at rest).
#include <gtest/gtest.h>

#include <cmath>

#include "plant_test_util.hpp"

namespace exo::sim {
namespace {

using test::kDeg;

TEST(GravitySteadyState, ConstantFlexionTorqueBalancesGravityThighVertical) {
  for (double torque : {2.0, 6.0, 10.0, 14.0}) {
    PlantParams p;
    p.wearer.mode = WearerMode::ConstantTorque;
    p.wearer.constant_torque_nm = torque;
    p.leg.joint_damping_nm_s_per_rad = 3.0;  // settles in ~1 s (2 I / b = 0.34 s)
    const Plant plant(p);
    PlantState s = plant.initial_state_at(10.0 * kDeg);
    const PlantOutput o = test::run(plant, s, PlantInput{MotorMode::Off, 0.0}, 6000);
    const double mgl = plant.leg_model().total_first_moment_kg_m * kGravity_m_s2;
    const double expected = std::asin(torque / mgl);  // 6 Nm -> 23.84 deg
    EXPECT_NEAR(o.knee_angle_rad, expected, 0.05 * kDeg) << "torque " << torque;
    EXPECT_NEAR(o.knee_velocity_rad_s, 0.0, 1e-4);
    EXPECT_NEAR(o.spring_torque_nm, 0.0, 1e-3);  // motor off: spring unloaded at rest
    EXPECT_FALSE(o.on_extension_stop || o.on_flexion_stop);
  }
}

TEST(GravitySteadyState, HandComputedAngleFor6Nm) {
  PlantParams p;
  p.wearer.mode = WearerMode::ConstantTorque;
  p.wearer.constant_torque_nm = 6.0;
  p.leg.joint_damping_nm_s_per_rad = 3.0;
  const Plant plant(p);
  PlantState s = plant.initial_state_at(0.0);
  const PlantOutput o = test::run(plant, s, PlantInput{MotorMode::Off, 0.0}, 6000);
  // m g l_c = 1.513268 kg m * 9.81 = 14.8452 Nm; asin(6 / 14.8452) = 23.839 deg.
  EXPECT_NEAR(o.knee_angle_rad / kDeg, 23.839, 0.05);
}

TEST(GravitySteadyState, SeatedLegHangsAtThighAngle) {
  PlantParams p;
  p.wearer.mode = WearerMode::ConstantTorque;
  p.wearer.constant_torque_nm = -5.0;  // extension torque: the shank rises above hanging
  p.leg.thigh_angle_rad = 90.0 * kDeg;
  p.leg.joint_damping_nm_s_per_rad = 3.0;
  const Plant plant(p);
  PlantState s = plant.initial_state_at(90.0 * kDeg);
  const PlantOutput o = test::run(plant, s, PlantInput{MotorMode::Off, 0.0}, 6000);
  const double mgl = plant.leg_model().total_first_moment_kg_m * kGravity_m_s2;
  // -5 + mgl sin(90 deg - q) = 0  ->  q = 90 deg - asin(5 / mgl).
  EXPECT_NEAR(o.knee_angle_rad, 90.0 * kDeg - std::asin(5.0 / mgl), 0.05 * kDeg);
}

}  // namespace
}  // namespace exo::sim
