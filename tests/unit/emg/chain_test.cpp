// Processing chain (Chen Sec. V-A: HP 20 Hz, rectify, LP 10 Hz, 2nd-order Butterworth, 1 kHz).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "exo/emg/emg.hpp"

using namespace exo::emg;

namespace {

constexpr double kFs = 1000.0;

EstimatorParams unit_mvc_params(Chain chain) {
  EstimatorParams p;
  p.chain = chain;
  for (auto& ch : p.channels) ch.mvc_mv = 1.0;  // activation == envelope in mV
  p.calibrated = true;
  return p;
}

EmgInput all_channels(double v) {
  EmgInput in;
  for (auto& r : in.raw_mv) r = static_cast<float>(v);
  return in;
}

// Continuous 2nd-order Butterworth low-pass unit step response (zeta = 1/sqrt 2, wn = 2 pi fc).
double butterworth2_step(double t, double fc_hz) {
  const double wn = 2.0 * std::numbers::pi * fc_hz;
  const double zeta = 1.0 / std::sqrt(2.0);
  const double wd = wn * std::sqrt(1.0 - zeta * zeta);
  return 1.0 - std::exp(-zeta * wn * t) *
                   (std::cos(wd * t) + zeta / std::sqrt(1.0 - zeta * zeta) * std::sin(wd * t));
}

}  // namespace

TEST(Chain, ChenPresetIsHp20RectifyLp10Normalise) {
  const Chain c = chen_chain();
  ASSERT_EQ(c.count, 4u);
  EXPECT_EQ(c.stages[0].kind, StageKind::HighPass);
  EXPECT_EQ(c.stages[0].order, 2);
  EXPECT_DOUBLE_EQ(c.stages[0].f1_hz, 20.0);
  EXPECT_EQ(c.stages[1].kind, StageKind::Rectify);
  EXPECT_EQ(c.stages[2].kind, StageKind::LowPass);
  EXPECT_EQ(c.stages[2].order, 2);
  EXPECT_DOUBLE_EQ(c.stages[2].f1_hz, 10.0);
  EXPECT_EQ(c.stages[3].kind, StageKind::NormaliseMvc);
  EXPECT_DOUBLE_EQ(EstimatorParams{}.sample_rate_hz, 1000.0);
}

// A constant-amplitude sine near 100 Hz: after HP (gain |H_hp(f)|), rectification (mean 2/pi of
// the amplitude) and LP (DC gain 1, ripple at 2f attenuated ~500x), the envelope converges to
// 2/pi * A * |H_hp(f)|.
// Why 105 Hz and not 100 Hz: at 1 kHz a 100 Hz sine has 10 samples per period and the 10th
// harmonic of |sin| aliases onto DC, so the mean of the *sampled* rectified sine depends on the
// phase (0.616 instead of 2/pi = 0.637 at zero phase). At 105 Hz (21 periods in 200 samples) the
// samples cover 200 equispaced phases, whose |sin| mean is 2/pi within 2e-5, and the nearest
// alias (10 * 105 Hz -> 50 Hz) is attenuated 25x by the 10 Hz low pass.
constexpr double kCarrierHz = 105.0;
TEST(Chain, SineEnvelopeConvergesToRectifiedMean) {
  for (const auto& [name, chain] :
       {std::pair{"chen", chen_chain()}, std::pair{"vantilt", vantilt_chain()}}) {
    const EstimatorParams p = unit_mvc_params(chain);
    const Estimator est(p);
    EstimatorState st = est.initial_state();
    const double amplitude_mv = 0.8, f = kCarrierHz;
    const double h = std::abs(response(est.stage_filter(0), f, kFs));
    const double expected = 2.0 / std::numbers::pi * amplitude_mv * h;
    ASSERT_GT(h, 0.99);  // sanity: 100 Hz is in the pass band of both chains

    double sum = 0.0, worst = 0.0;
    int n_avg = 0;
    for (int n = 0; n < 2000; ++n) {
      const double x = amplitude_mv * std::sin(2.0 * std::numbers::pi * f * n / kFs);
      const EstimateOutput out = est.step(all_channels(x), st);
      if (n >= 1000) {  // transients (time constants ~ 20 ms) long gone
        sum += out.activations[0];
        ++n_avg;
        worst = std::max(worst, std::abs(out.activations[0] - expected));
        for (std::size_t c = 1; c < kChannels; ++c)
          EXPECT_DOUBLE_EQ(out.activations[c], out.activations[0]);
      }
    }
    // 1000 samples = 5 whole periods of the sampled sine (and whole periods of 210 Hz, 50 Hz).
    EXPECT_NEAR(sum / n_avg, expected, 1e-4 * expected) << name;
    EXPECT_LT(worst, 0.005 * expected) << name;  // residual ripple
  }
}

// A step in amplitude: the envelope follows the 10 Hz 2nd-order Butterworth low pass's step
// response (overshoot ~4.3 %, 2 % settling ~95 ms), from the old to the new rectified mean.
TEST(Chain, AmplitudeStepSettlesLikeTheLowPass) {
  const Estimator est(unit_mvc_params(chen_chain()));
  EstimatorState st = est.initial_state();
  const double f = kCarrierHz, a1 = 0.4, a2 = 1.0;
  const double h = std::abs(response(est.stage_filter(0), f, kFs));
  const double e1 = 2.0 / std::numbers::pi * a1 * h, e2 = 2.0 / std::numbers::pi * a2 * h;
  const int step_at = 1000;  // 105 whole carrier periods: the step falls on a zero crossing
  double peak = 0.0;
  int settled_from = -1;
  for (int n = 0; n < 1400; ++n) {
    const double a = n < step_at ? a1 : a2;
    const double x = a * std::sin(2.0 * std::numbers::pi * f * n / kFs);
    const double e = est.step(all_channels(x), st).activations[0];
    if (n == step_at - 1) {
      EXPECT_NEAR(e, e1, 0.005 * e1);
    }
    if (n < step_at) continue;
    const double t = (n - step_at) / kFs;
    const double frac = (e - e1) / (e2 - e1);
    peak = std::max(peak, frac);
    // Within 0.03 of the continuous 10 Hz Butterworth step response: the residue is carrier
    // ripple, the HP's transient at the amplitude change and the bilinear map (max seen 0.019).
    EXPECT_NEAR(frac, butterworth2_step(t, 10.0), 0.03) << "t = " << t;
    if (std::abs(frac - 1.0) > 0.02) {
      settled_from = -1;
    } else if (settled_from < 0) {
      settled_from = n - step_at;
    }
  }
  EXPECT_GT(peak, 1.02);  // the 2nd-order Butterworth overshoots by ~4.3 %
  EXPECT_LT(peak, 1.07);
  ASSERT_GE(settled_from, 0);
  EXPECT_GT(settled_from, 60);   // not settled in 60 ms ...
  EXPECT_LT(settled_from, 130);  // ... but within ~0.1 s
}

TEST(Chain, ActivationShapeFollowsKaravasEq3) {
  Chain c;
  c.push({StageKind::Rectify, 0, 0, 0, 0});
  c.push({StageKind::NormaliseMvc, 0, 0, 0, 0});
  c.push({StageKind::ActivationShape, 0, 0, 0, -2.0});
  EstimatorParams p = unit_mvc_params(c);
  p.channels[0].mvc_mv = 2.0;
  const Estimator est(p);
  EstimatorState st = est.initial_state();
  const EstimateOutput out = est.step(all_channels(-0.5), st);
  const double u0 = 0.25, u1 = 0.5;  // |x| / mvc
  EXPECT_NEAR(out.activations[0], (std::exp(-2.0 * u0) - 1.0) / (std::exp(-2.0) - 1.0), 1e-12);
  EXPECT_NEAR(out.activations[1], (std::exp(-2.0 * u1) - 1.0) / (std::exp(-2.0) - 1.0), 1e-12);
}

TEST(Chain, ValidateRejectsIncompleteOrBadChains) {
  EstimatorParams p;
  p.chain = Chain{};
  p.chain.push({StageKind::LowPass, 2, 600.0, 0, 0});  // above Nyquist, no rectify, no MVC
  const auto e = p.validate();
  EXPECT_EQ(e.size(), 3u);
  bool cutoff = false, rect = false, mvc = false;
  for (const auto& m : e) {
    cutoff |= m.find("cutoff") != std::string::npos;
    rect |= m.find("rectify") != std::string::npos;
    mvc |= m.find("normalise_mvc") != std::string::npos;
  }
  EXPECT_TRUE(cutoff && rect && mvc);
  EXPECT_THROW(Estimator{p}, std::invalid_argument);
  EXPECT_TRUE(EstimatorParams{}.validate().empty());
}
