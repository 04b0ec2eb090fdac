// Controller::step() must not touch the heap (Drake-style allocation counting).
#include <gtest/gtest.h>

#include "allocation_counter.hpp"

#include <cmath>
#include <cstdlib>
#include <limits>
#include <new>
#include <numbers>
#include <vector>

#include "exo/control/controller.hpp"

using exo::test::g_allocations;
using exo::test::g_counting;
namespace {
std::vector<int>* volatile g_escape = nullptr;  // keeps the probe allocation from being elided
}  // namespace

using namespace exo::control;

TEST(ControlNoAlloc, CounterWorks) {
  g_allocations = 0;
  g_counting = true;
  g_escape = new std::vector<int>(10);
  g_counting = false;
  delete g_escape;
  EXPECT_GE(g_allocations, 1);
}

TEST(ControlNoAlloc, StepDoesNotAllocate) {
  for (ReferenceForm form : {ReferenceForm::Absolute, ReferenceForm::OffsetFromMeasured}) {
    ControllerParams p;
    p.admittance.form = form;
    p.gravity_ff = true;
    p.gravity_moment_nm = 5.0;
    const Controller ctl(p);
    ControllerState st = ctl.initial_state();
    double sink = 0.0;
    g_allocations = 0;
    g_counting = true;
    for (int n = 0; n < 10000; ++n) {
      const double t = n * 1e-3;
      ControllerInput in{Mode::Admittance, 20.0 * std::sin(3.0 * t), true, 0.8 + 0.5 * std::sin(t),
                         0.5 * std::cos(t)};
      if (n % 1000 < 10) in.mode = Mode::Transparent;  // mode switches
      if (n % 777 == 0) in.human_torque_nm = std::numeric_limits<double>::quiet_NaN();  // invalid
      if (n % 501 == 0) in.estimate_valid = false;
      if (n % 333 == 0) in.human_torque_nm = 500.0;  // clamp / saturate
      const ControllerOutput out = ctl.step(in, st);
      sink += out.torque_ref_nm + out.reference_angle_rad;
    }
    g_counting = false;
    EXPECT_EQ(g_allocations, 0);
    EXPECT_TRUE(std::isfinite(sink));
  }
}
