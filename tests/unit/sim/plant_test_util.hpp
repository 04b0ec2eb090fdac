// Shared helpers for the exo::sim plant tests.
#pragma once

#include <cmath>
#include <numbers>
#include <vector>

#include "exo/sim/plant.hpp"

namespace exo::sim::test {

inline constexpr double kDeg = std::numbers::pi / 180.0;

// Runs n steps with a constant input; returns the last output.
inline PlantOutput run(const Plant& plant, PlantState& state, const PlantInput& input, int n) {
  PlantOutput out{};
  for (int i = 0; i < n; ++i) out = plant.step(input, state);
  return out;
}

inline double rms(const std::vector<double>& x) {
  double s = 0.0;
  for (double v : x) s += v * v;
  return x.empty() ? 0.0 : std::sqrt(s / static_cast<double>(x.size()));
}

inline double mean(const std::vector<double>& x) {
  double s = 0.0;
  for (double v : x) s += v;
  return x.empty() ? 0.0 : s / static_cast<double>(x.size());
}

}  // namespace exo::sim::test
