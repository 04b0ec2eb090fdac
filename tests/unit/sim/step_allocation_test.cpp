// Plant::step() must not allocate: the global operator new is replaced by a counting one that
// counts only while a thread-local flag is set.
#include <gtest/gtest.h>

#include "allocation_counter.hpp"

#include <cstdlib>
#include <new>

#include "plant_test_util.hpp"

using exo::test::g_allocations;
using exo::test::g_counting;

namespace exo::sim {
namespace {

struct CountScope {
  CountScope() {
    g_allocations = 0;
    g_counting = true;
  }
  ~CountScope() { g_counting = false; }
};

TEST(StepAllocation, CounterWorks) {
  long n = 0;
  {
    CountScope scope;
    int* volatile p = new int(3);  // volatile: the pair may not be elided
    delete p;
    n = g_allocations;
  }
  EXPECT_EQ(n, 1);
}

TEST(StepAllocation, TenThousandStepsAllocateNothing) {
  for (WearerMode mode :
       {WearerMode::Gait, WearerMode::Hold, WearerMode::ConstantTorque, WearerMode::Passive}) {
    PlantParams p;
    p.wearer.mode = mode;
    p.wearer.constant_torque_nm = 150.0;  // saturating
    const Plant plant(p);
    PlantState s = plant.initial_state();
    double ff = 0.0, checksum = 0.0;
    long allocations = 0;
    {
      CountScope scope;
      for (int k = 0; k < 10000; ++k) {
        // Mix modes, saturating and non-finite references to walk through every branch.
        PlantInput in{(k / 500) % 2 == 0 ? MotorMode::Torque : MotorMode::Off, 0.3 * ff};
        if (k % 997 == 0) in.torque_ref_nm = 1e9;
        if (k % 1999 == 0) in.torque_ref_nm = std::nan("");
        const PlantOutput o = plant.step(in, s);
        ff = o.feedforward_human_torque_nm;
        checksum += o.emg_raw_mv[0] + o.knee_angle_rad;
      }
      allocations = g_allocations;
    }
    EXPECT_EQ(allocations, 0) << "wearer mode " << static_cast<int>(mode);
    EXPECT_TRUE(std::isfinite(checksum));
  }
}

}  // namespace
}  // namespace exo::sim
