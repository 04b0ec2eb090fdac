// The per-tick path never allocates: a global operator new counter around every on_*, check_*,
// tick, request_* and pop_event call, through a whole escalation, latch and reset (Drake's
// limit_malloc tests do the same).
#include <gtest/gtest.h>

#include "allocation_counter.hpp"

#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <limits>
#include <new>

#include "safety_test_support.hpp"

using exo::test::g_allocations;
using exo::test::g_counting;

namespace exo::safety {
namespace {

using test::Harness;
using test::ms;

struct Counting {
  Counting() {
    g_allocations = 0;
    g_counting = true;
  }
  ~Counting() { g_counting = false; }
};

TEST(SafetyNoAllocation, CounterSeesAnAllocation) {
  std::size_t seen = 0;
  {
    Counting c;
    auto* p = new int(3);
    seen = g_allocations;
    delete p;
  }
  EXPECT_EQ(seen, 1u);
}

TEST(SafetyNoAllocation, NothingInTheLoopAllocates) {
  Harness h;  // construction allocates, as it may
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Event e;
  std::size_t allocations = 0;
  bool accepted = false;
  {
    Counting c;
    h.run_ms(200);                              // healthy
    h.stream("exo/actuator_command", false);    // misses, warning, stop, e-stop
    h.run_ms(60);
    h.sup.request_reset("alice", "too early", h.now);  // refused: still silent
    h.stream("exo/actuator_command", true);
    h.joint = {deg_to_rad(119.0), 7.0, 75.0};   // warnings, with formatted details
    h.run_ms(5);
    h.joint = {nan, -std::numeric_limits<double>::infinity(), 95.0};
    h.validity_flags = 4;
    h.torque_ref_nm = nan;
    h.motor_on = true;
    h.run_ms(150);
    h.sup.on_liveliness(0, false, h.now);
    h.sup.on_liveliness(0, true, h.now);
    h.sup.on_heartbeat(1, h.now, static_cast<uint8_t>(Lifecycle::Error));
    h.service("controller", false);
    h.run_ms(600);
    h.sup.request_estop("exoctl", "button", h.now);
    while (h.sup.pop_event(e)) {
    }
    for (int i = 0; i < 300; ++i) h.sup.request_estop("exoctl", "ring overflow", h.now);  // overflow
    while (h.sup.pop_event(e)) {
    }
    h.joint = {deg_to_rad(60.0), 0.0, 0.0};
    h.validity_flags = 0;
    h.torque_ref_nm = 0.0;
    h.motor_on = false;
    h.service("controller", true);
    h.lifecycle[1] = static_cast<uint8_t>(Lifecycle::Active);
    h.run_ms(200);
    h.sup.request_reset("", "", h.now);
    accepted = h.sup.request_reset("alice", "all clear", h.now).accepted;
    (void)h.sup.stream_stats(0);
    (void)h.sup.active_cause_count();
    allocations = g_allocations;
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_TRUE(accepted);  // the scenario really went through a latch and a reset
  EXPECT_GT(h.sup.events_dropped(), 0u);
  EXPECT_EQ(h.sup.level(), Level::Ok);
}

}  // namespace
}  // namespace exo::safety
