// Anthropometrics: Winter Table 4.1 / Fig. 4.1 scaled by body mass and height, plus the
// exoskeleton shank link of Vantilt Table 2. Numbers hand-computed for 75 kg / 1.75 m.
#include <gtest/gtest.h>

#include "exo/sim/plant.hpp"

namespace exo::sim {
namespace {

TEST(Anthropometrics, HandComputedValuesFor75kg175m) {
  const LegModel leg = LegModel::from_subject(SubjectParams{75.0, 1.75});
  // Shank: 0.0465 * 75 kg; 0.246 * 1.75 m; COM 0.433 L; I_com = m (0.302 L)^2.
  EXPECT_NEAR(leg.shank_mass_kg, 3.4875, 1e-12);
  EXPECT_NEAR(leg.shank_length_m, 0.4305, 1e-12);
  EXPECT_NEAR(leg.shank_com_from_knee_m, 0.1864065, 1e-9);
  EXPECT_NEAR(leg.shank_inertia_com_kg_m2, 0.058948725, 1e-8);
  // Foot: 0.0145 * 75 kg; foot length 0.152 * 1.75 m; COM at L + 0.5 * 0.039 * 1.75 m;
  // I_com = m (0.475 * 0.266 m)^2.
  EXPECT_NEAR(leg.foot_mass_kg, 1.0875, 1e-12);
  EXPECT_NEAR(leg.foot_length_m, 0.266, 1e-12);
  EXPECT_NEAR(leg.foot_com_from_knee_m, 0.464625, 1e-9);
  EXPECT_NEAR(leg.foot_inertia_com_kg_m2, 0.017361201, 1e-8);
  // Human shank + foot lumped about the knee (parallel axis).
  EXPECT_NEAR(leg.human_mass_kg, 4.575, 1e-12);
  EXPECT_NEAR(leg.human_first_moment_kg_m, 1.155372356, 1e-8);
  EXPECT_NEAR(leg.human_inertia_kg_m2, 0.432256999, 1e-8);
  // Plus Vantilt Table 2 right lower leg: 1.96 kg, COM 0.1826 m, I_com 0.0118 kg m^2.
  EXPECT_NEAR(leg.exo.mass_kg, 1.96, 1e-12);
  EXPECT_NEAR(leg.total_mass_kg, 6.535, 1e-12);
  EXPECT_NEAR(leg.total_first_moment_kg_m, 1.513268356, 1e-8);
  EXPECT_NEAR(leg.total_inertia_kg_m2, 0.509408809, 1e-8);
}

TEST(Anthropometrics, AgreesWithWinterCombinedFootAndLegRow) {
  // Winter Table 4.1 "foot and leg": 0.061 M, COM 0.606 of leg length, radius of gyration 0.735
  // of leg length about the knee. Our two-segment model must agree within 6 %.
  const LegModel leg = LegModel::from_subject(SubjectParams{75.0, 1.75});
  const double length = 0.246 * 1.75;
  EXPECT_NEAR(leg.human_mass_kg, 0.061 * 75.0, 1e-9);
  EXPECT_NEAR(leg.human_com_from_knee_m() / (0.606 * length), 1.0, 0.06);
  const double winter_inertia = 0.061 * 75.0 * (0.735 * length) * (0.735 * length);
  EXPECT_NEAR(leg.human_inertia_kg_m2 / winter_inertia, 1.0, 0.06);
}

TEST(Anthropometrics, ScalesLinearlyWithMassAndQuadraticallyWithHeight) {
  const LegModel a = LegModel::from_subject(SubjectParams{75.0, 1.75});
  const LegModel b = LegModel::from_subject(SubjectParams{150.0, 1.75});
  const LegModel c = LegModel::from_subject(SubjectParams{75.0, 1.75 * 1.2});
  EXPECT_NEAR(b.human_mass_kg, 2.0 * a.human_mass_kg, 1e-12);
  EXPECT_NEAR(b.human_inertia_kg_m2, 2.0 * a.human_inertia_kg_m2, 1e-12);
  EXPECT_NEAR(b.human_com_from_knee_m(), a.human_com_from_knee_m(), 1e-12);
  EXPECT_NEAR(c.shank_length_m, 1.2 * a.shank_length_m, 1e-12);
  EXPECT_NEAR(c.human_inertia_kg_m2, 1.44 * a.human_inertia_kg_m2, 1e-12);
  EXPECT_NEAR(c.human_first_moment_kg_m, 1.2 * a.human_first_moment_kg_m, 1e-12);
  // The exoskeleton link does not scale with the subject.
  EXPECT_DOUBLE_EQ(b.total_mass_kg - b.human_mass_kg, 1.96);
}

TEST(Anthropometrics, PlantUsesTheDerivedModel) {
  const Plant plant(PlantParams{});
  EXPECT_NEAR(plant.leg_model().total_inertia_kg_m2, 0.509408809, 1e-8);
  // Thigh vertical: gravity at 90 deg flexion = -m g l_c (extending).
  EXPECT_NEAR(plant.gravity_torque_nm(std::numbers::pi / 2.0), -1.513268356 * 9.81, 1e-7);
  EXPECT_NEAR(plant.gravity_torque_nm(0.0), 0.0, 1e-12);
}

}  // namespace
}  // namespace exo::sim
