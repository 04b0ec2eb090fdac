// Per-stream statistics: samples, sequence gaps and lost samples, longest arrival gap.
#include <gtest/gtest.h>

#include "safety_test_support.hpp"

namespace exo::safety {
namespace {

using test::ms;

TEST(SafetyStreamStats, CountsSamplesSequenceGapsAndLongestGap) {
  Supervisor s(test::stack_policy());
  s.start(0);
  const int k = s.stream_index("exo/joint_state");
  s.on_sample(k, ms(1), 10);
  s.on_sample(k, ms(2), 11);
  s.on_sample(k, ms(3), 14);  // 12 and 13 lost
  s.on_sample(k, ms(7), 15);  // 4 ms gap
  s.on_sample(k, ms(8), 15);  // duplicate: a gap, nothing lost
  const auto st = s.stream_stats(k);
  EXPECT_EQ(st.samples, 5u);
  EXPECT_EQ(st.seq_gaps, 2u);
  EXPECT_EQ(st.seq_lost, 2u);
  EXPECT_EQ(st.max_gap_ns, ms(4));
  EXPECT_EQ(st.deadline_misses, 0u);
  EXPECT_EQ(s.stream_stats(s.stream_index("emg/raw")).samples, 0u);
}

}  // namespace
}  // namespace exo::safety
