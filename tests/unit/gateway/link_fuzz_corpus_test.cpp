// The fuzz target's invariants (tests/fuzz/link_parser_fuzz.cpp) over its seed corpus and a few
// hand-made inputs, with the project's own compiler: a broken invariant aborts this test.
#include <gtest/gtest.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace {

int run(const std::vector<uint8_t>& input) {
  return LLVMFuzzerTestOneInput(input.data(), input.size());
}

TEST(LinkFuzzCorpus, EverySeedKeepsTheInvariants) {
  size_t seeds = 0;
  for (const auto& entry : std::filesystem::directory_iterator(EXO_LINK_CORPUS_DIR)) {
    if (!entry.is_regular_file()) continue;
    std::ifstream in(entry.path(), std::ios::binary);
    const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                     std::istreambuf_iterator<char>());
    EXPECT_EQ(run(bytes), 0) << entry.path();
    ++seeds;
  }
  EXPECT_GE(seeds, 10u);
}

TEST(LinkFuzzCorpus, HandMadeInputs) {
  EXPECT_EQ(run({}), 0);
  EXPECT_EQ(run({0x07}), 0);                 // asks for 7 chunk sizes it does not have
  EXPECT_EQ(run(std::vector<uint8_t>(1000, 0xA5)), 0);
  std::vector<uint8_t> pairs(1 + 1000);
  for (size_t i = 1; i < pairs.size(); ++i) pairs[i] = (i % 2) ? 0xA5 : 0x5A;
  EXPECT_EQ(run(pairs), 0);
  pairs[0] = 0x09;  // one chunk size, give up partial frames after every chunk
  EXPECT_EQ(run(pairs), 0);
}

}  // namespace
