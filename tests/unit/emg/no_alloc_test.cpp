// Estimator::step() must not touch the heap (Drake-style allocation counting).
#include <gtest/gtest.h>

#include "allocation_counter.hpp"

#include <cmath>
#include <cstdlib>
#include <limits>
#include <new>
#include <numbers>
#include <vector>

#include "exo/emg/emg.hpp"

using exo::test::g_allocations;
using exo::test::g_counting;
namespace {
std::vector<int>* volatile g_escape = nullptr;  // keeps the probe allocation from being elided
}  // namespace

using namespace exo::emg;

TEST(EmgNoAlloc, CounterWorks) {
  g_allocations = 0;
  g_counting = true;
  g_escape = new std::vector<int>(10);
  g_counting = false;
  delete g_escape;
  EXPECT_GE(g_allocations, 1);
}

TEST(EmgNoAlloc, StepDoesNotAllocate) {
  for (const char* chain : {"chen", "vantilt"}) {
    EstimatorParams p = *default_params(chain);
    p.calibrated = true;
    const Estimator est(p);
    EstimatorState st = est.initial_state();
    double sink = 0.0;
    g_allocations = 0;
    g_counting = true;
    for (int n = 0; n < 10000; ++n) {
      EmgInput in;
      for (std::size_t c = 0; c < kChannels; ++c) {
        in.raw_mv[c] =
            static_cast<float>(0.3 * std::sin(2.0 * std::numbers::pi * 80.0 * n / 1000.0));
      }
      if (n % 97 == 0) in.raw_mv[1] = std::numeric_limits<float>::quiet_NaN();  // flag paths too
      if (n % 89 == 0) in.raw_mv[2] = 9.0f;                                     // saturation
      if (n > 6000) in.raw_mv[3] = 0.0f;                                        // electrode off
      const EstimateOutput out = est.step(in, st);
      sink += out.torque_nm + out.stiffness_nm_per_rad;
    }
    g_counting = false;
    EXPECT_EQ(g_allocations, 0) << chain;
    EXPECT_TRUE(std::isfinite(sink));
  }
}
