// Plant::step() must not allocate: the global operator new is replaced by a counting one that
// counts only while a thread-local flag is set.
#include <gtest/gtest.h>

#include <cstdlib>
#include <new>

#include "plant_test_util.hpp"

namespace {
thread_local bool g_counting = false;
thread_local long g_allocations = 0;

void* counted_alloc(std::size_t size) {
  if (g_counting) ++g_allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
}  // namespace

void* operator new(std::size_t size) {
  return counted_alloc(size);
}
void* operator new[](std::size_t size) {
  return counted_alloc(size);
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  if (g_counting) ++g_allocations;
  return std::malloc(size == 0 ? 1 : size);
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  if (g_counting) ++g_allocations;
  return std::malloc(size == 0 ? 1 : size);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}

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
    auto* p = new int(3);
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
