// EstimatorParams from key/value configuration (start-up only; may allocate and reports errors).
#include <cmath>
#include <functional>

#include "exo/common/parse_number.hpp"

#include "exo/emg/emg.hpp"

namespace exo::emg {

using exo::parse_number;
using exo::trim;

std::optional<EstimatorParams> default_params(std::string_view chain_name) {
  EstimatorParams p;
  if (chain_name == "chen") {
    p.chain = chen_chain();
  } else if (chain_name == "vantilt") {
    p.chain = vantilt_chain();
  } else {
    return std::nullopt;
  }
  return p;
}

std::optional<EstimatorParams> params_from_config(const std::map<std::string, std::string>& kv,
                                                  std::vector<std::string>& errors) {
  const std::size_t errors_before = errors.size();
  EstimatorParams p;
  if (const auto it = kv.find("chain"); it != kv.end()) {
    if (auto d = default_params(trim(it->second))) {
      p = *d;
    } else {
      errors.push_back("chain: unknown chain '" + it->second + "' (expected chen or vantilt)");
    }
  }

  std::map<std::string, double*, std::less<>> numbers{
      {"alpha", &p.alpha_per_rad},
      {"beta", &p.beta_nm_per_rad},
      {"stiffness_min_nm_per_rad", &p.stiffness_min_nm_per_rad},
      {"stiffness_max_nm_per_rad", &p.stiffness_max_nm_per_rad},
      {"adc_full_scale_mv", &p.adc_full_scale_mv},
      {"electrode_off_ms", &p.electrode_off_ms},
      {"electrode_off_variance_mv2", &p.electrode_off_variance_mv2},
      {"variance_window_ms", &p.variance_window_ms},
      {"sample_rate_hz", &p.sample_rate_hz},
  };
  for (std::size_t c = 0; c < kChannels; ++c) {
    numbers.emplace("gain_" + std::string(kChannelNames[c]), &p.channels[c].gain_nm);
    numbers.emplace("mvc_" + std::string(kChannelNames[c]), &p.channels[c].mvc_mv);
  }

  std::size_t calibration_keys = 0;
  std::optional<bool> calibrated;
  for (const auto& [key, value] : kv) {
    if (key == "chain") continue;
    if (key == "calibrated") {
      const auto v = trim(value);
      if (v == "true" || v == "1") {
        calibrated = true;
      } else if (v == "false" || v == "0") {
        calibrated = false;
      } else {
        errors.push_back("calibrated: expected true or false, got '" + value + "'");
      }
      continue;
    }
    const auto it = numbers.find(key);
    if (it == numbers.end()) {
      errors.push_back("unknown key '" + key + "'");
      continue;
    }
    if (const auto v = parse_number(value)) {
      *it->second = *v;
      if (key.rfind("gain_", 0) == 0 || key.rfind("mvc_", 0) == 0) ++calibration_keys;
    } else {
      errors.push_back(key + ": expected a finite number, got '" + value + "'");
    }
  }
  // Calibrated only when every gain and MVC was given, unless stated explicitly.
  p.calibrated = calibrated.value_or(calibration_keys == 2 * kChannels);

  for (auto& e : p.validate()) errors.push_back(std::move(e));
  if (errors.size() != errors_before) return std::nullopt;
  return p;
}

}  // namespace exo::emg
