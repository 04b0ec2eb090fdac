// Validity flags: non-finite input, saturation, electrode off, uncalibrated model.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "exo/emg/emg.hpp"

using namespace exo::emg;

namespace {

constexpr double kFs = 1000.0;

EstimatorParams calibrated_chen() {
  EstimatorParams p;
  p.calibrated = true;
  return p;
}

// 100 Hz sine of 0.1 mV on every channel (a connected electrode with modest activity).
EmgInput sine(int n, double amplitude_mv = 0.1) {
  EmgInput in;
  for (std::size_t c = 0; c < kChannels; ++c) {
    in.raw_mv[c] =
        static_cast<float>(amplitude_mv * std::sin(2.0 * std::numbers::pi * 100.0 * n / kFs +
                                                   0.3 * static_cast<double>(c)));
  }
  return in;
}

bool all_finite(const EstimateOutput& o) {
  bool ok = std::isfinite(o.torque_nm) && std::isfinite(o.stiffness_index_nm) &&
            std::isfinite(o.stiffness_nm_per_rad);
  for (double a : o.activations) ok = ok && std::isfinite(a);
  return ok;
}

}  // namespace

TEST(Validity, ChannelBitsAreDistinct) {
  std::uint32_t seen = kNonFiniteInput | kSaturated | kElectrodeOff | kUncalibrated;
  for (std::uint32_t kind : {kNonFiniteInput, kSaturated, kElectrodeOff}) {
    for (std::size_t c = 0; c < kChannels; ++c) {
      const std::uint32_t b = channel_bit(kind, c);
      EXPECT_EQ(seen & b, 0u) << kind << " " << c;
      seen |= b;
    }
  }
  EXPECT_EQ(channel_bit(kElectrodeOff, kBF), 1u << 18);
}

TEST(Validity, NonFiniteInputIsFlaggedOnItsChannelAndOutputStaysFinite) {
  const Estimator est(calibrated_chen());
  EstimatorState st = est.initial_state();
  for (int n = 0; n < 500; ++n) ASSERT_EQ(est.step(sine(n), st).validity, 0u);

  const float bad[] = {std::numeric_limits<float>::quiet_NaN(),
                       std::numeric_limits<float>::infinity(),
                       -std::numeric_limits<float>::infinity()};
  int n = 500;
  for (float b : bad) {
    for (int k = 0; k < 20; ++k, ++n) {
      EmgInput in = sine(n);
      in.raw_mv[kVL] = b;
      const EstimateOutput out = est.step(in, st);
      EXPECT_TRUE(all_finite(out));
      EXPECT_FALSE(out.valid);
      EXPECT_EQ(out.channel_flags[kVL], kNonFiniteInput);
      EXPECT_EQ(out.channel_flags[kVM], 0u);
      EXPECT_EQ(out.channel_flags[kBF], 0u);
      EXPECT_EQ(out.validity, kNonFiniteInput | channel_bit(kNonFiniteInput, kVL));
    }
  }
  for (const auto& ch : st.channels) {
    EXPECT_TRUE(std::isfinite(ch.mean_mv) && std::isfinite(ch.variance_mv2));
    for (const auto& f : ch.filters)
      for (const auto& s : f) EXPECT_TRUE(std::isfinite(s.z1) && std::isfinite(s.z2));
  }
  // Clears as soon as the input is finite again.
  const EstimateOutput out = est.step(sine(n), st);
  EXPECT_EQ(out.validity, 0u);
  EXPECT_TRUE(out.valid);
}

TEST(Validity, SaturationAtAdcFullScale) {
  EstimatorParams p = calibrated_chen();
  p.adc_full_scale_mv = 2.5;
  const Estimator est(p);
  EstimatorState st = est.initial_state();
  for (int n = 0; n < 100; ++n) est.step(sine(n), st);
  EmgInput in = sine(100);
  in.raw_mv[kST] = -2.5f;  // |raw| >= full scale
  in.raw_mv[kBF] = 2.49f;  // just inside
  EstimateOutput out = est.step(in, st);
  EXPECT_EQ(out.channel_flags[kST], kSaturated);
  EXPECT_EQ(out.channel_flags[kBF], 0u);
  EXPECT_EQ(out.validity, kSaturated | channel_bit(kSaturated, kST));
  EXPECT_FALSE(out.valid);
  out = est.step(sine(101), st);
  EXPECT_EQ(out.validity, 0u);
}

TEST(Validity, ElectrodeOffAfterConfiguredTimeAndClearedWhenSignalReturns) {
  EstimatorParams p = calibrated_chen();
  p.electrode_off_ms = 200.0;
  const Estimator est(p);
  EstimatorState st = est.initial_state();
  int n = 0;
  for (; n < 1000; ++n) ASSERT_EQ(est.step(sine(n), st).validity, 0u) << n;

  // Channel BF goes flat (a constant offset: variance decays, the mean does not matter).
  const int off_at = n;
  int first_quiet = -1, first_flag = -1;
  for (; n < off_at + 1000; ++n) {
    EmgInput in = sine(n);
    in.raw_mv[kBF] = 0.7f;
    const EstimateOutput out = est.step(in, st);
    if (first_quiet < 0 && st.channels[kBF].variance_mv2 < p.electrode_off_variance_mv2)
      first_quiet = n;
    if (first_flag < 0 && (out.channel_flags[kBF] & kElectrodeOff) != 0) {
      first_flag = n;
      EXPECT_EQ(out.validity, kElectrodeOff | channel_bit(kElectrodeOff, kBF));
      EXPECT_FALSE(out.valid);
    }
    for (std::size_t c : {kVM, kVL, kST}) EXPECT_EQ(out.channel_flags[c], 0u);
  }
  ASSERT_GE(first_quiet, 0);
  ASSERT_GE(first_flag, 0);
  // Flagged exactly when the variance has stayed below the threshold for 200 samples (200 ms)...
  EXPECT_EQ(first_flag - first_quiet, 199);
  // ...which is never earlier than 200 ms after the signal went flat, and not much later.
  EXPECT_GE(first_flag - off_at, 199);
  EXPECT_LT(first_flag - off_at, 600);

  // Signal returns: cleared within a few milliseconds.
  int cleared_after = -1;
  for (int k = 0; k < 50; ++k, ++n) {
    const EstimateOutput out = est.step(sine(n), st);
    if (out.channel_flags[kBF] == 0 && cleared_after < 0) cleared_after = k;
  }
  ASSERT_GE(cleared_after, 0);
  EXPECT_LE(cleared_after, 5);
}

TEST(Validity, ShortDropoutIsNotElectrodeOff) {
  const Estimator est(calibrated_chen());
  EstimatorState st = est.initial_state();
  int n = 0;
  for (; n < 500; ++n) est.step(sine(n), st);
  for (int k = 0; k < 250; ++k, ++n) {  // 250 ms flat: variance needs ~150 ms to decay first
    EmgInput in = sine(n);
    in.raw_mv[kVM] = 0.0f;
    EXPECT_EQ(est.step(in, st).channel_flags[kVM] & kElectrodeOff, 0u) << k;
  }
}

TEST(Validity, UncalibratedModelIsFlagged) {
  const Estimator est(EstimatorParams{});  // defaults: calibrated = false
  EstimatorState st = est.initial_state();
  const EstimateOutput out = est.step(sine(0), st);
  EXPECT_EQ(out.validity, kUncalibrated);
  EXPECT_FALSE(out.valid);
  EXPECT_TRUE(all_finite(out));
}
