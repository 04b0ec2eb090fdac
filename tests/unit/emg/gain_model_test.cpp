// Gain model tau = sum_i sign_i gain_i envelope_i / mvc_i (+ = flexion; extensors negative),
// Karavas eq. 11 stiffness index and eq. 12 joint stiffness.
#include <gtest/gtest.h>

#include "exo/emg/emg.hpp"

using namespace exo::emg;

namespace {

// A filter-free chain: envelope = |raw|, so a constant raw gives a known envelope at once.
EstimatorParams params() {
  EstimatorParams p;
  p.chain = Chain{};
  p.chain.push({StageKind::Rectify, 0, 0, 0, 0});
  p.chain.push({StageKind::NormaliseMvc, 0, 0, 0, 0});
  p.channels = {ChannelParams{80.0, 0.4}, ChannelParams{60.0, 0.5}, ChannelParams{40.0, 0.2},
                ChannelParams{30.0, 0.25}};
  p.calibrated = true;
  p.alpha_per_rad = 1.5;
  p.beta_nm_per_rad = 10.0;
  return p;
}

EstimateOutput one_step(const EstimatorParams& p, std::array<float, 4> raw) {
  const Estimator est(p);
  EstimatorState st = est.initial_state();
  return est.step(EmgInput{raw}, st);
}

}  // namespace

TEST(GainModel, ChannelOrderAndSigns) {
  EXPECT_EQ(kChannelNames[kVM], "vm");
  EXPECT_EQ(kChannelNames[kVL], "vl");
  EXPECT_EQ(kChannelNames[kBF], "bf");
  EXPECT_EQ(kChannelNames[kST], "st");
  EXPECT_LT(kChannelSign[kVM], 0.0);  // extensors -> extension (negative) torque
  EXPECT_LT(kChannelSign[kVL], 0.0);
  EXPECT_GT(kChannelSign[kBF], 0.0);  // flexors -> flexion (positive) torque
  EXPECT_GT(kChannelSign[kST], 0.0);
}

TEST(GainModel, HandComputedTorqueStiffnessIndexAndStiffness) {
  // activations: 0.2/0.4 = 0.5, 0.1/0.5 = 0.2, 0.1/0.2 = 0.5, 0.05/0.25 = 0.2
  // extensors: 80*0.5 + 60*0.2 = 52 N m; flexors: 40*0.5 + 30*0.2 = 26 N m
  // tau = 26 - 52 = -26 N m (net extension); STI = 52 + 26 = 78 N m; K = 1.5*78 + 10 = 127 N m/rad
  const EstimateOutput out = one_step(params(), {0.2f, -0.1f, 0.1f, 0.05f});
  EXPECT_NEAR(out.activations[0], 0.5, 1e-6);
  EXPECT_NEAR(out.activations[1], 0.2, 1e-6);
  EXPECT_NEAR(out.activations[2], 0.5, 1e-6);
  EXPECT_NEAR(out.activations[3], 0.2, 1e-6);
  EXPECT_NEAR(out.torque_nm, -26.0, 1e-4);
  EXPECT_NEAR(out.stiffness_index_nm, 78.0, 1e-4);
  EXPECT_NEAR(out.stiffness_nm_per_rad, 127.0, 1e-4);
  EXPECT_TRUE(out.valid);
  EXPECT_EQ(out.validity, 0u);
}

TEST(GainModel, FlexorsAloneGivePositiveTorqueExtensorsAloneNegative) {
  const EstimateOutput flex = one_step(params(), {0.0f, 0.0f, 0.2f, 0.0f});
  EXPECT_NEAR(flex.torque_nm, 40.0, 1e-4);  // BF at MVC: +40 N m (flexion)
  const EstimateOutput ext = one_step(params(), {0.4f, 0.0f, 0.0f, 0.0f});
  EXPECT_NEAR(ext.torque_nm, -80.0, 1e-4);  // VM at MVC: -80 N m (extension)
}

TEST(GainModel, CoContractionRaisesStiffnessNotTorque) {
  // Balanced co-contraction: 52 N m of extensor and 52 N m of flexor torque -> net 0.
  EstimatorParams p = params();
  p.channels[kBF].gain_nm = 80.0;
  p.channels[kST].gain_nm = 60.0;
  p.channels[kBF].mvc_mv = 0.4;
  p.channels[kST].mvc_mv = 0.5;
  const EstimateOutput relaxed = one_step(p, {0.02f, 0.01f, 0.02f, 0.01f});
  const EstimateOutput stiff = one_step(p, {0.2f, 0.1f, 0.2f, 0.1f});
  EXPECT_NEAR(relaxed.torque_nm, 0.0, 1e-4);
  EXPECT_NEAR(stiff.torque_nm, 0.0, 1e-4);
  EXPECT_NEAR(stiff.stiffness_index_nm, 104.0, 1e-4);
  EXPECT_NEAR(relaxed.stiffness_index_nm, 10.4, 1e-4);
  EXPECT_GT(stiff.stiffness_nm_per_rad, relaxed.stiffness_nm_per_rad);
}

TEST(GainModel, StiffnessClampedToConfiguredRange) {
  EstimatorParams p = params();
  p.alpha_per_rad = 5.0;  // 5 * 78 + 10 = 400 -> clamped to the default 200 N m/rad
  EXPECT_NEAR(one_step(p, {0.2f, 0.1f, 0.1f, 0.05f}).stiffness_nm_per_rad, 200.0, 1e-9);
  p.alpha_per_rad = 0.0;
  p.beta_nm_per_rad = -5.0;  // below the minimum 0
  EXPECT_NEAR(one_step(p, {0.2f, 0.1f, 0.1f, 0.05f}).stiffness_nm_per_rad, 0.0, 1e-12);
}

TEST(GainModel, NegativeFilterUndershootIsClippedToZeroActivation) {
  // Low pass after rectification undershoots after the input stops: activation stays >= 0.
  EstimatorParams p = params();
  p.chain = Chain{};
  p.chain.push({StageKind::Rectify, 0, 0, 0, 0});
  p.chain.push({StageKind::LowPass, 2, 10.0, 0, 0});
  p.chain.push({StageKind::NormaliseMvc, 0, 0, 0, 0});
  const Estimator est(p);
  EstimatorState st = est.initial_state();
  for (int n = 0; n < 300; ++n) est.step(EmgInput{{0.3f, 0.3f, 0.3f, 0.3f}}, st);
  bool saw_zero = false;
  for (int n = 0; n < 300; ++n) {
    const EstimateOutput out = est.step(EmgInput{{0.0f, 0.0f, 0.0f, 0.0f}}, st);
    for (double a : out.activations) EXPECT_GE(a, 0.0);
    saw_zero |= out.activations[0] == 0.0;
  }
  EXPECT_TRUE(saw_zero);  // the undershoot happened and was clipped
}
