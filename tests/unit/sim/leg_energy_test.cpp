// Leg energy: undamped free swing conserves mechanical energy; with damping it only decreases.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "plant_test_util.hpp"

namespace exo::sim {
namespace {

using test::kDeg;

// Seated (thigh horizontal): the shank hangs at 90 deg flexion, so a +-30 deg swing reaches no
// stop.
PlantParams free_swing_params(double joint_damping, double rotor_damping) {
  PlantParams p;
  p.wearer.mode = WearerMode::Passive;
  p.leg.thigh_angle_rad = 90.0 * kDeg;
  p.leg.joint_damping_nm_s_per_rad = joint_damping;
  p.sea.rotor_damping_nm_s_per_rad = rotor_damping;
  return p;
}

TEST(LegEnergy, ConservedWithoutDampingOverThreeSeconds) {
  const Plant plant(free_swing_params(0.0, 0.0));
  PlantState s = plant.initial_state_at(120.0 * kDeg - 2.0 * kDeg);  // 28 deg from hanging
  const double e0 = plant.mechanical_energy_j(s);
  // Energy that is being exchanged: potential at the release point relative to the bottom.
  const double swing_energy =
      plant.leg_model().total_first_moment_kg_m * kGravity_m_s2 * (1.0 - std::cos(28.0 * kDeg));
  double max_dev = 0.0, min_q = 10.0, max_q = -10.0;
  int crossings = 0;
  double prev = s.knee_angle_rad - 90.0 * kDeg;
  for (int k = 0; k < 3000; ++k) {
    const PlantOutput o = plant.step(PlantInput{MotorMode::Off, 0.0}, s);
    ASSERT_FALSE(o.on_flexion_stop || o.on_extension_stop);
    max_dev = std::max(max_dev, std::abs(plant.mechanical_energy_j(s) - e0));
    min_q = std::min(min_q, o.knee_angle_rad);
    max_q = std::max(max_q, o.knee_angle_rad);
    const double x = o.knee_angle_rad - 90.0 * kDeg;
    if ((x > 0.0) != (prev > 0.0)) ++crossings;
    prev = x;
  }
  EXPECT_LT(max_dev, 1e-3 * swing_energy);  // 0.1 % of the exchanged energy
  EXPECT_GT(crossings, 4);                  // it really swings (~0.86 Hz)
  EXPECT_LT(max_q, 120.0 * kDeg);
  EXPECT_GT(min_q, 60.0 * kDeg - 1.0 * kDeg);  // symmetric swing, nearly full amplitude
}

TEST(LegEnergy, DecreasesMonotonicallyWithDamping) {
  for (const auto& [joint_b, rotor_b] :
       {std::pair{0.2, 0.0}, std::pair{0.0, 0.6}, std::pair{0.2, 0.6}}) {
    const Plant plant(free_swing_params(joint_b, rotor_b));
    PlantState s = plant.initial_state_at(115.0 * kDeg, 0.0);
    const double e0 = plant.mechanical_energy_j(s);
    double e_prev = e0;
    for (int k = 0; k < 3000; ++k) {
      plant.step(PlantInput{MotorMode::Off, 0.0}, s);
      const double e = plant.mechanical_energy_j(s);
      ASSERT_LE(e, e_prev + 1e-6) << "step " << k << " joint_b " << joint_b << " rotor_b "
                                  << rotor_b;
      e_prev = e;
    }
    EXPECT_LT(e_prev,
              e0 - 0.05 * (e0 - (-plant.leg_model().total_first_moment_kg_m * kGravity_m_s2)));
  }
}

}  // namespace
}  // namespace exo::sim
