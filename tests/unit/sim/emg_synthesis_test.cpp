// Synthetic raw EMG: band-limited (20-450 Hz) Gaussian noise scaled by amplitude * activation
// plus white sensor noise; activations from the wearer's torque (extension = negative torque).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "plant_test_util.hpp"

namespace exo::sim {
namespace {

constexpr std::size_t kVM = 0, kVL = 1, kBF = 2, kST = 3;

PlantParams constant_torque(double torque_nm, uint64_t seed = 7) {
  PlantParams p;
  p.wearer.mode = WearerMode::ConstantTorque;
  p.wearer.constant_torque_nm = torque_nm;
  p.emg.seed = seed;
  return p;
}

// Records n samples of every channel (after a 200 ms filter warm-up).
std::array<std::vector<double>, kEmgChannels> record(const Plant& plant, int n,
                                                     PlantOutput* last = nullptr) {
  PlantState s = plant.initial_state_at(30.0 * test::kDeg);
  std::array<std::vector<double>, kEmgChannels> x;
  PlantOutput o{};
  for (int k = 0; k < n + 200; ++k) {
    o = plant.step(PlantInput{MotorMode::Off, 0.0}, s);
    if (k < 200) continue;
    for (std::size_t c = 0; c < x.size(); ++c) x[c].push_back(o.emg_raw_mv[c]);
  }
  if (last != nullptr) *last = o;
  return x;
}

TEST(EmgSynthesis, DeterministicForASeed) {
  const Plant a(constant_torque(-30.0, 42)), b(constant_torque(-30.0, 42)),
      c(constant_torque(-30.0, 43));
  const auto xa = record(a, 2000), xb = record(b, 2000), xc = record(c, 2000);
  for (std::size_t ch = 0; ch < xa.size(); ++ch) {
    EXPECT_EQ(xa[ch], xb[ch]);
    EXPECT_NE(xa[ch], xc[ch]);
  }
  // Re-running from a fresh initial state of the same plant reproduces the sequence too.
  EXPECT_EQ(record(a, 500)[kVM], std::vector<double>(xa[kVM].begin(), xa[kVM].begin() + 500));
}

TEST(EmgSynthesis, ExtensionTorqueActivatesExtensorsOnly) {
  PlantOutput o{};
  const Plant plant(constant_torque(-40.0));  // negative = extension
  record(plant, 10, &o);
  EXPECT_NEAR(o.activation[kVM], 0.05 + 0.95 * 0.4, 1e-12);
  EXPECT_NEAR(o.activation[kVL], 0.05 + 0.95 * 0.4, 1e-12);
  EXPECT_NEAR(o.activation[kBF], 0.05, 1e-12);
  EXPECT_NEAR(o.activation[kST], 0.05, 1e-12);
  const Plant flex(constant_torque(+60.0));
  record(flex, 10, &o);
  EXPECT_NEAR(o.activation[kBF], 0.05 + 0.95 * 0.6, 1e-12);
  EXPECT_NEAR(o.activation[kVM], 0.05, 1e-12);
}

TEST(EmgSynthesis, RmsGrowsWithActivationAndMatchesAmplitude) {
  double prev_rms = 0.0;
  for (double torque : {0.0, -20.0, -60.0, -100.0}) {
    PlantOutput o{};
    const Plant plant(constant_torque(torque));
    const auto x = record(plant, 4000, &o);
    const double r = test::rms(x[kVM]);
    EXPECT_GT(r, prev_rms * 1.2) << "torque " << torque;
    // RMS = amplitude (1 mV) * activation, sensor noise (0.01 mV) negligible; 4000 samples of
    // band-limited noise: a few % sampling error.
    EXPECT_NEAR(r / o.activation[kVM], 1.0, 0.1) << "torque " << torque;
    EXPECT_NEAR(test::rms(x[kBF]) / o.activation[kBF], 1.0, 0.15);  // flexors at baseline
    prev_rms = r;
  }
}

TEST(EmgSynthesis, AmplitudePerChannelAndSensorNoiseFloor) {
  PlantParams p = constant_torque(-50.0);
  p.emg.amplitude_mv = {2.0, 0.5, 1.0, 0.0};
  p.emg.sensor_noise_mv = 0.01;
  PlantOutput o{};
  const Plant plant(p);
  const auto x = record(plant, 4000, &o);
  EXPECT_NEAR(test::rms(x[kVM]) / test::rms(x[kVL]), 4.0, 0.4);
  EXPECT_NEAR(test::rms(x[kST]), 0.01, 0.001);  // zero amplitude: only the sensor noise remains
}

TEST(EmgSynthesis, ZeroMeanAndBroadband) {
  const Plant plant(constant_torque(-60.0));
  const auto x = record(plant, 4000);
  for (const auto& ch : x) {
    const double r = test::rms(ch);
    EXPECT_LT(std::abs(test::mean(ch)), 0.05 * r);
    // Zero crossings: band-limited 20-450 Hz noise crosses zero hundreds of times a second
    // (a 100 Hz sine would give 200/s; a line spectrum at low frequency far fewer).
    int crossings = 0;
    for (std::size_t k = 1; k < ch.size(); ++k) crossings += (ch[k] > 0.0) != (ch[k - 1] > 0.0);
    EXPECT_GT(crossings / 4.0, 250.0);  // per second
    // Normalised autocorrelation: ~0 at 50 ms (no periodicity), and no line at any lag 5..200 ms.
    auto autocorr = [&](std::size_t lag) {
      double num = 0.0, den = 0.0;
      for (std::size_t k = 0; k + lag < ch.size(); ++k) num += ch[k] * ch[k + lag];
      for (double v : ch) den += v * v;
      return num / den;
    };
    EXPECT_LT(std::abs(autocorr(50)), 0.1);
    double worst = 0.0;
    for (std::size_t lag = 5; lag <= 200; ++lag) worst = std::max(worst, std::abs(autocorr(lag)));
    EXPECT_LT(worst, 0.15);
  }
}

TEST(EmgSynthesis, ActivationsStayInUnitIntervalDuringGaitAndSaturation) {
  for (double torque : {-1e6, -100.0, 0.0, 100.0, 1e6}) {
    PlantOutput o{};
    const Plant plant(constant_torque(torque));
    record(plant, 5, &o);
    for (double a : o.activation) {
      EXPECT_GE(a, 0.0);
      EXPECT_LE(a, 1.0);
    }
  }
  const Plant gait(PlantParams{});
  PlantState s = gait.initial_state();
  double max_ext = 0.0, max_flex = 0.0;
  for (int k = 0; k < 3000; ++k) {
    const PlantOutput o = gait.step(PlantInput{MotorMode::Off, 0.0}, s);
    for (double a : o.activation) {
      ASSERT_GE(a, 0.0);
      ASSERT_LE(a, 1.0);
    }
    max_ext = std::max(max_ext, o.activation[kVM]);
    max_flex = std::max(max_flex, o.activation[kBF]);
  }
  EXPECT_GT(max_ext, 0.06);  // both groups are used over a cycle
  EXPECT_GT(max_flex, 0.06);
}

}  // namespace
}  // namespace exo::sim
