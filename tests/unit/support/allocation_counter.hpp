// Drake-style allocation counting for the no-allocation tests: linking allocation_counter.cpp
// replaces the global operator new/delete with versions that count the calls a thread makes
// while its flag is set.
#pragma once

namespace exo::test {

extern thread_local bool g_counting;      // count this thread's allocations while true
extern thread_local long g_allocations;   // allocations counted so far on this thread

// Counts from zero for its lifetime.
class AllocationScope {
 public:
  AllocationScope() {
    g_allocations = 0;
    g_counting = true;
  }
  ~AllocationScope() { g_counting = false; }
  AllocationScope(const AllocationScope&) = delete;
  AllocationScope& operator=(const AllocationScope&) = delete;
  long count() const { return g_allocations; }
};

}  // namespace exo::test
