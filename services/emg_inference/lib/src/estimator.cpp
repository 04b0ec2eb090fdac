// EMG chain, gain model, stiffness index and validity flags.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "exo/emg/emg.hpp"

namespace exo::emg {

bool Chain::push(const Stage& s) noexcept {
  if (count >= stages.size()) return false;
  stages[count++] = s;
  return true;
}

Chain chen_chain() {
  Chain c;
  c.push({StageKind::HighPass, 2, 20.0, 0.0, 0.0});
  c.push({StageKind::Rectify, 0, 0.0, 0.0, 0.0});
  c.push({StageKind::LowPass, 2, 10.0, 0.0, 0.0});
  c.push({StageKind::NormaliseMvc, 0, 0.0, 0.0, 0.0});
  return c;
}

Chain vantilt_chain() {
  Chain c;
  c.push({StageKind::BandPass, 2, 20.0, 400.0, 0.0});
  c.push({StageKind::Rectify, 0, 0.0, 0.0, 0.0});
  c.push({StageKind::LowPass, 2, 10.0, 0.0, 0.0});
  c.push({StageKind::NormaliseMvc, 0, 0.0, 0.0, 0.0});
  return c;
}

namespace {

bool finite_positive(double v) {
  return std::isfinite(v) && v > 0.0;
}

std::optional<SosCascade> design(const Stage& s, double fs_hz) {
  switch (s.kind) {
    case StageKind::HighPass:
      return design_butterworth_highpass(s.order, s.f1_hz, fs_hz);
    case StageKind::LowPass:
      return design_butterworth_lowpass(s.order, s.f1_hz, fs_hz);
    case StageKind::BandPass:
      return design_butterworth_bandpass(s.order, s.f1_hz, s.f2_hz, fs_hz);
    default:
      return SosCascade{};
  }
}

std::string stage_name(std::size_t i) {
  return "chain stage " + std::to_string(i);
}

}  // namespace

std::vector<std::string> EstimatorParams::validate() const {
  std::vector<std::string> e;
  if (!finite_positive(sample_rate_hz)) e.push_back("sample_rate_hz must be finite and > 0");

  if (chain.count > kMaxStages) e.push_back("chain has more than kMaxStages stages");
  std::size_t rectify = 0, normalise = 0;
  std::size_t normalise_at = kMaxStages;
  for (std::size_t i = 0; i < std::min(chain.count, kMaxStages); ++i) {
    const Stage& s = chain.stages[i];
    switch (s.kind) {
      case StageKind::HighPass:
      case StageKind::LowPass:
        if (s.order < 1 || s.order > static_cast<int>(2 * kMaxSections)) {
          e.push_back(stage_name(i) + ": filter order must be 1.." +
                      std::to_string(2 * kMaxSections));
        }
        if (!(std::isfinite(s.f1_hz) && s.f1_hz > 0.0 && s.f1_hz < 0.5 * sample_rate_hz)) {
          e.push_back(stage_name(i) + ": cutoff must be in (0, sample_rate_hz / 2) Hz");
        }
        break;
      case StageKind::BandPass:
        if (s.order < 1 || s.order > static_cast<int>(kMaxSections)) {
          e.push_back(stage_name(i) + ": band-pass order must be 1.." +
                      std::to_string(kMaxSections));
        }
        if (!(std::isfinite(s.f1_hz) && std::isfinite(s.f2_hz) && s.f1_hz > 0.0 &&
              s.f1_hz < s.f2_hz && s.f2_hz < 0.5 * sample_rate_hz)) {
          e.push_back(stage_name(i) + ": band edges must satisfy 0 < lo < hi < sample_rate_hz / 2");
        }
        break;
      case StageKind::Rectify:
        ++rectify;
        break;
      case StageKind::NormaliseMvc:
        ++normalise;
        normalise_at = i;
        break;
      case StageKind::ActivationShape:
        if (!(std::isfinite(s.shape) && s.shape > -3.0 && s.shape < 0.0)) {
          e.push_back(stage_name(i) + ": activation shape A must be in (-3, 0) (Karavas eq. 3)");
        }
        if (i < normalise_at) {
          e.push_back(stage_name(i) + ": activation shape must come after normalise_mvc");
        }
        break;
      default:
        e.push_back(stage_name(i) + ": unknown stage kind");
    }
  }
  if (rectify == 0) e.push_back("chain needs a rectify stage");
  if (normalise != 1) e.push_back("chain needs exactly one normalise_mvc stage");

  for (std::size_t c = 0; c < kChannels; ++c) {
    const std::string n(kChannelNames[c]);
    if (!(std::isfinite(channels[c].gain_nm) && channels[c].gain_nm >= 0.0)) {
      e.push_back("gain_" + n + " must be finite and >= 0 N m (the sign is fixed by the muscle)");
    }
    if (!finite_positive(channels[c].mvc_mv))
      e.push_back("mvc_" + n + " must be finite and > 0 mV");
  }
  if (!std::isfinite(alpha_per_rad)) e.push_back("alpha must be finite");
  if (!std::isfinite(beta_nm_per_rad)) e.push_back("beta must be finite");
  if (!(std::isfinite(stiffness_min_nm_per_rad) && std::isfinite(stiffness_max_nm_per_rad) &&
        stiffness_min_nm_per_rad >= 0.0 && stiffness_min_nm_per_rad <= stiffness_max_nm_per_rad)) {
    e.push_back("stiffness limits must be finite with 0 <= min <= max N m/rad");
  }
  if (!finite_positive(adc_full_scale_mv)) e.push_back("adc_full_scale_mv must be finite and > 0");
  if (!finite_positive(electrode_off_variance_mv2)) {
    e.push_back("electrode_off_variance_mv2 must be finite and > 0");
  }
  if (!finite_positive(electrode_off_ms)) e.push_back("electrode_off_ms must be finite and > 0");
  if (!finite_positive(variance_window_ms))
    e.push_back("variance_window_ms must be finite and > 0");
  if (finite_positive(sample_rate_hz) && finite_positive(electrode_off_ms) &&
      electrode_off_ms * 1e-3 * sample_rate_hz > 1e9) {
    e.push_back("electrode_off_ms is unreasonably long");
  }
  return e;
}

Estimator::Estimator(const EstimatorParams& params) : params_(params) {
  const auto problems = params_.validate();
  if (!problems.empty()) {
    std::string msg = "invalid EMG estimator parameters:";
    for (const auto& p : problems) msg += "\n  " + p;
    throw std::invalid_argument(msg);
  }
  for (std::size_t i = 0; i < params_.chain.count; ++i) {
    // validate() checked the ranges, so the designs exist.
    filters_[i] = design(params_.chain.stages[i], params_.sample_rate_hz).value();
  }
  const double window_samples = params_.variance_window_ms * 1e-3 * params_.sample_rate_hz;
  variance_alpha_ = 1.0 - std::exp(-1.0 / std::max(window_samples, 1.0));
  electrode_off_samples_ = static_cast<std::uint32_t>(
      std::ceil(params_.electrode_off_ms * 1e-3 * params_.sample_rate_hz));
}

EstimatorState Estimator::initial_state() const {
  return EstimatorState{};
}

EstimateOutput Estimator::step(const EmgInput& input, EstimatorState& state) const noexcept {
  EstimateOutput out;
  const EstimatorParams& p = params_;

  for (std::size_t c = 0; c < kChannels; ++c) {
    ChannelState& cs = state.channels[c];
    std::uint32_t flags = 0;
    double x = static_cast<double>(input.raw_mv[c]);
    if (!std::isfinite(x)) {
      flags |= kNonFiniteInput;
      x = 0.0;  // keep the filter state finite
    } else if (std::abs(x) >= p.adc_full_scale_mv) {
      flags |= kSaturated;
    }

    // O(1) exponentially weighted mean and variance of the raw signal (West/Finch update); a
    // non-finite sample counts as 0 here too, so a dead (NaN) channel also ends up electrode-off.
    const double diff = x - cs.mean_mv;
    const double incr = variance_alpha_ * diff;
    cs.mean_mv += incr;
    cs.variance_mv2 = (1.0 - variance_alpha_) * (cs.variance_mv2 + diff * incr);
    if (cs.variance_mv2 < p.electrode_off_variance_mv2) {
      if (cs.quiet_samples < electrode_off_samples_) ++cs.quiet_samples;
    } else {
      cs.quiet_samples = 0;
    }
    if (cs.quiet_samples >= electrode_off_samples_) flags |= kElectrodeOff;

    // Processing chain.
    double v = x;
    for (std::size_t i = 0; i < p.chain.count; ++i) {
      const Stage& s = p.chain.stages[i];
      switch (s.kind) {
        case StageKind::HighPass:
        case StageKind::LowPass:
        case StageKind::BandPass:
          v = process(filters_[i], v, cs.filters[i]);
          break;
        case StageKind::Rectify:
          v = std::abs(v);
          break;
        case StageKind::NormaliseMvc:
          v /= p.channels[c].mvc_mv;
          break;
        case StageKind::ActivationShape:
          // Karavas eq. 3: a = (e^{A u} - 1) / (e^A - 1), A in (-3, 0).
          v = std::expm1(s.shape * v) / std::expm1(s.shape);
          break;
      }
    }
    // Activation is non-negative by definition; the low pass can undershoot below 0 after a drop.
    out.activations[c] = std::isfinite(v) ? std::max(v, 0.0) : 0.0;

    out.channel_flags[c] = flags;
    out.validity |= flags;
    for (const std::uint32_t kind : {kNonFiniteInput, kSaturated, kElectrodeOff}) {
      if ((flags & kind) != 0) out.validity |= channel_bit(kind, c);
    }
  }
  if (!p.calibrated) out.validity |= kUncalibrated;

  // Gain model: tau_human_nm = sum_i sign_i * gain_i * a_i, a_i = envelope_i / mvc_i
  // (extensors sign -1, flexors +1; + = flexion torque).
  double extensor_nm = 0.0, flexor_nm = 0.0;  // magnitudes of the group torques
  for (std::size_t c = 0; c < kChannels; ++c) {
    const double muscle_nm = p.channels[c].gain_nm * out.activations[c];
    (kChannelSign[c] < 0.0 ? extensor_nm : flexor_nm) += muscle_nm;
  }
  out.torque_nm = flexor_nm - extensor_nm;
  // Karavas eq. 11: STI = |sum agonist torques| + |sum antagonist torques| (N m), i.e. the sum of
  // the two group torques, which grows with co-contraction while the net torque does not.
  out.stiffness_index_nm = std::abs(extensor_nm) + std::abs(flexor_nm);
  // Karavas eq. 12: K = alpha * STI + beta (N m/rad), clamped to the configured range.
  out.stiffness_nm_per_rad =
      std::clamp(p.alpha_per_rad * out.stiffness_index_nm + p.beta_nm_per_rad,
                 p.stiffness_min_nm_per_rad, p.stiffness_max_nm_per_rad);

  out.valid = (out.validity & kInvalidMask) == 0;
  return out;
}

}  // namespace exo::emg
