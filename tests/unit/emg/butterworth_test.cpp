// Butterworth design (prewarped bilinear transform) and the Direct Form II transposed biquad.
//
// Reference coefficients were computed independently of the library: the analog transfer
// function was written out as a polynomial, s = (1 - z^-1)/(1 + z^-1) substituted symbolically
// with prewarped W = tan(pi f / fs), and the result normalised (plain Python, no scipy). The
// 10 Hz low pass matches scipy.signal.butter(2, 10, fs=1000).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "exo/emg/emg.hpp"

using namespace exo::emg;

namespace {

// Product of the cascade's sections as polynomials in z^-1 (numerator, denominator).
std::pair<std::vector<double>, std::vector<double>> polynomials(const SosCascade& c) {
  std::vector<double> num{1.0}, den{1.0};
  auto mul = [](const std::vector<double>& a, const std::vector<double>& b) {
    std::vector<double> r(a.size() + b.size() - 1, 0.0);
    for (std::size_t i = 0; i < a.size(); ++i)
      for (std::size_t j = 0; j < b.size(); ++j) r[i + j] += a[i] * b[j];
    return r;
  };
  for (std::size_t i = 0; i < c.count; ++i) {
    const Biquad& s = c.sections[i];
    num = mul(num, {s.b0, s.b1, s.b2});
    den = mul(den, {1.0, s.a1, s.a2});
  }
  return {num, den};
}

void expect_coeffs(const std::vector<double>& got, const std::vector<double>& want, double tol) {
  ASSERT_GE(got.size(), want.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    const double w = i < want.size() ? want[i] : 0.0;
    EXPECT_NEAR(got[i], w, tol) << "coefficient " << i;
  }
}

double mag(const SosCascade& c, double f, double fs) {
  return std::abs(response(c, f, fs));
}

const double kMinus3dB = 1.0 / std::sqrt(2.0);

}  // namespace

TEST(Butterworth, Lowpass2nd10HzAt1kHzMatchesReference) {
  const auto c = design_butterworth_lowpass(2, 10.0, 1000.0);
  ASSERT_TRUE(c);
  ASSERT_EQ(c->count, 1u);
  const Biquad& s = c->sections[0];
  EXPECT_NEAR(s.b0, 0.000944691843840, 1e-14);
  EXPECT_NEAR(s.b1, 0.001889383687680, 1e-14);
  EXPECT_NEAR(s.b2, 0.000944691843840, 1e-14);
  EXPECT_NEAR(s.a1, -1.911197067426073, 1e-14);
  EXPECT_NEAR(s.a2, 0.914975834801434, 1e-14);
}

TEST(Butterworth, Highpass2nd20HzAt1kHzMatchesReference) {
  // b0 = (1 - a1 + a2) / 4 for a 2nd-order high pass with unity Nyquist gain.
  const auto c = design_butterworth_highpass(2, 20.0, 1000.0);
  ASSERT_TRUE(c);
  ASSERT_EQ(c->count, 1u);
  const Biquad& s = c->sections[0];
  EXPECT_NEAR(s.b0, 0.914969144113083, 1e-14);
  EXPECT_NEAR(s.b1, -1.829938288226165, 1e-14);
  EXPECT_NEAR(s.b2, 0.914969144113083, 1e-14);
  EXPECT_NEAR(s.a1, -1.822694925196308, 1e-14);
  EXPECT_NEAR(s.a2, 0.837181651256023, 1e-14);
}

TEST(Butterworth, Lowpass3rdOrderOddMatchesReference) {
  const auto c = design_butterworth_lowpass(3, 50.0, 1000.0);
  ASSERT_TRUE(c);
  EXPECT_EQ(c->count, 2u);
  const auto [num, den] = polynomials(*c);
  expect_coeffs(
      num,
      {2.898194633721430e-03, 8.694583901164290e-03, 8.694583901164290e-03, 2.898194633721430e-03},
      1e-14);
  expect_coeffs(den, {1.0, -2.374094743709352, 1.929355669091215, -0.532075368312092}, 1e-13);
}

TEST(Butterworth, Bandpass2nd20To400HzMatchesReference) {
  const auto c = design_butterworth_bandpass(2, 20.0, 400.0, 1000.0);
  ASSERT_TRUE(c);
  EXPECT_EQ(c->count, 2u);
  const auto [num, den] = polynomials(*c);
  expect_coeffs(
      num, {5.825177969900296e-01, 0.0, -1.165035593980059e+00, 0.0, 5.825177969900296e-01}, 1e-13);
  expect_coeffs(den,
                {1.0, -0.687445014590618, -0.815708586229188, 0.193936127552403, 0.347665394851723},
                1e-13);
}

TEST(Butterworth, Bandpass1stOrderPrototypeMatchesReference) {
  const auto c = design_butterworth_bandpass(1, 20.0, 400.0, 1000.0);
  ASSERT_TRUE(c);
  ASSERT_EQ(c->count, 1u);
  const Biquad& s = c->sections[0];
  EXPECT_NEAR(s.b0, 0.716369321123713, 1e-14);
  EXPECT_NEAR(s.b1, 0.0, 1e-14);
  EXPECT_NEAR(s.b2, -0.716369321123713, 1e-14);
  EXPECT_NEAR(s.a1, -0.383218565628539, 1e-14);
  EXPECT_NEAR(s.a2, -0.432738642247426, 1e-14);
}

TEST(Butterworth, MinusThreeDecibelsAtCutoffAndUnityPassband) {
  const double fs = 1000.0;
  for (int order = 1; order <= 8; ++order) {
    for (double fc : {5.0, 10.0, 20.0, 100.0, 300.0}) {
      const auto lp = design_butterworth_lowpass(order, fc, fs);
      const auto hp = design_butterworth_highpass(order, fc, fs);
      ASSERT_TRUE(lp && hp) << order << " " << fc;
      EXPECT_NEAR(mag(*lp, fc, fs), kMinus3dB, 1e-12) << "LP order " << order << " fc " << fc;
      EXPECT_NEAR(mag(*hp, fc, fs), kMinus3dB, 1e-12) << "HP order " << order << " fc " << fc;
      EXPECT_NEAR(mag(*lp, 0.0, fs), 1.0, 1e-12);     // DC gain 1 (LP)
      EXPECT_NEAR(mag(*hp, 0.0, fs), 0.0, 1e-12);     // DC gain 0 (HP)
      EXPECT_NEAR(mag(*lp, fs / 2, fs), 0.0, 1e-9);   // zero at Nyquist (LP)
      EXPECT_NEAR(mag(*hp, fs / 2, fs), 1.0, 1e-12);  // unity at Nyquist (HP)
      // Butterworth magnitude after the bilinear map: |H|^2 = 1 / (1 + (tan(w/2)/tan(wc/2))^2N).
      const double f = 0.37 * fc;
      const double r = std::tan(std::numbers::pi * f / fs) / std::tan(std::numbers::pi * fc / fs);
      EXPECT_NEAR(mag(*lp, f, fs), 1.0 / std::sqrt(1.0 + std::pow(r, 2 * order)), 1e-12);
      EXPECT_NEAR(mag(*hp, f, fs), 1.0 / std::sqrt(1.0 + std::pow(1.0 / r, 2 * order)), 1e-12);
    }
  }
}

TEST(Butterworth, BandpassEdgesCentreAndStopbands) {
  const double fs = 1000.0;
  for (int order = 1; order <= 4; ++order) {
    const double lo = 20.0, hi = 400.0;
    const auto bp = design_butterworth_bandpass(order, lo, hi, fs);
    ASSERT_TRUE(bp);
    EXPECT_EQ(bp->count, static_cast<std::size_t>(order));
    EXPECT_NEAR(mag(*bp, lo, fs), kMinus3dB, 1e-12) << order;
    EXPECT_NEAR(mag(*bp, hi, fs), kMinus3dB, 1e-12) << order;
    const double centre_hz = fs / std::numbers::pi *
                             std::atan(std::sqrt(std::tan(std::numbers::pi * lo / fs) *
                                                 std::tan(std::numbers::pi * hi / fs)));
    EXPECT_NEAR(mag(*bp, centre_hz, fs), 1.0, 1e-12);
    EXPECT_NEAR(mag(*bp, 0.0, fs), 0.0, 1e-12);
    EXPECT_NEAR(mag(*bp, fs / 2, fs), 0.0, 1e-12);
  }
}

TEST(Butterworth, RejectsBadArguments) {
  EXPECT_FALSE(design_butterworth_lowpass(0, 10.0, 1000.0));
  EXPECT_FALSE(design_butterworth_lowpass(9, 10.0, 1000.0));
  EXPECT_FALSE(design_butterworth_lowpass(2, 0.0, 1000.0));
  EXPECT_FALSE(design_butterworth_lowpass(2, 500.0, 1000.0));
  EXPECT_FALSE(design_butterworth_highpass(2, NAN, 1000.0));
  EXPECT_FALSE(design_butterworth_highpass(2, 10.0, -1.0));
  EXPECT_FALSE(design_butterworth_bandpass(2, 400.0, 20.0, 1000.0));
  EXPECT_FALSE(design_butterworth_bandpass(5, 20.0, 400.0, 1000.0));
  EXPECT_FALSE(design_butterworth_bandpass(2, 20.0, 500.0, 1000.0));
}

// process() must implement the section's difference equation
// y[n] = b0 x[n] + b1 x[n-1] + b2 x[n-2] - a1 y[n-1] - a2 y[n-2].
TEST(Biquad, TransposedDirectFormIIMatchesDifferenceEquation) {
  const auto c = design_butterworth_highpass(2, 20.0, 1000.0);
  ASSERT_TRUE(c);
  const Biquad& s = c->sections[0];
  BiquadState st;
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 1.0);
  double x1 = 0, x2 = 0, y1 = 0, y2 = 0;
  for (int n = 0; n < 2000; ++n) {
    const double x = noise(rng);
    const double want = s.b0 * x + s.b1 * x1 + s.b2 * x2 - s.a1 * y1 - s.a2 * y2;
    const double got = process(s, x, st);
    ASSERT_NEAR(got, want, 1e-12) << n;
    x2 = x1;
    x1 = x;
    y2 = y1;
    y1 = want;
  }
}

// A steady sine through the cascade comes out with the amplitude |H(f)|.
TEST(Biquad, SteadyStateSineAmplitudeMatchesResponse) {
  const double fs = 1000.0, f = 15.0;
  const auto c = design_butterworth_lowpass(4, 10.0, fs);
  ASSERT_TRUE(c);
  CascadeState st{};
  double peak = 0.0;
  for (int n = 0; n < 4000; ++n) {
    const double y = process(*c, std::sin(2.0 * std::numbers::pi * f * n / fs), st);
    if (n >= 3000) peak = std::max(peak, std::abs(y));
  }
  // Sampled peak of a 15 Hz sine at 1 kHz is within cos(pi f / fs) of the true amplitude.
  const double h = mag(*c, f, fs);
  EXPECT_LE(peak, h * (1.0 + 1e-9));
  EXPECT_GE(peak, h * std::cos(std::numbers::pi * f / fs));
}
