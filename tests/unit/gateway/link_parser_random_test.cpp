// Randomized streams (ruckig-style invariants over many generated inputs): good frames of every
// type with random payloads, interleaved with garbage, corrupted frames and truncated frames, fed
// in random pieces. Every good frame comes out, in order, and the counters add up.
#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <vector>

#include "exo/gateway/link_protocol.hpp"
#include "link_test_frames.hpp"

namespace exo::link {
namespace {

using test::append;
using test::conserved;
using test::has_sync_pair;
using test::wire_of;

struct Generator {
  std::mt19937_64 rng;
  std::array<uint32_t, kFrameTypeCount> seq{};
  explicit Generator(uint64_t seed) : rng(seed) { seq = {10, 500, 0xFFFFFFF0u}; }

  uint8_t byte() { return static_cast<uint8_t>(rng() & 0xFFu); }
  int32_t i32() { return static_cast<int32_t>(static_cast<uint32_t>(rng())); }
  uint32_t u32() { return static_cast<uint32_t>(rng()); }
  size_t below(size_t n) { return static_cast<size_t>(rng() % n); }

  // A good frame of a random type with a random payload, numbered in its type's sequence.
  std::vector<uint8_t> frame() {
    std::vector<uint8_t> out(kMaxFrameSize);
    const auto type = static_cast<FrameType>(1 + below(kFrameTypeCount));
    const uint32_t n = seq[type_index(type)]++;
    size_t size = 0;
    switch (type) {
      case FrameType::Sensor: {
        SensorFrame s{u32(), i32(), i32(), i32(), i32(), i32(), i32(), i32(),
                      {static_cast<int16_t>(u32()), static_cast<int16_t>(u32()),
                       static_cast<int16_t>(u32()), static_cast<int16_t>(u32())},
                      static_cast<uint16_t>(u32()), u32(), static_cast<uint16_t>(u32())};
        size = encode_sensor(s, n, out.data(), out.size());
        break;
      }
      case FrameType::Command: {
        CommandFrame c{u32(), byte(), i32(), i32(), static_cast<uint16_t>(u32())};
        size = encode_command(c, n, out.data(), out.size());
        break;
      }
      case FrameType::BoardStatus: {
        BoardStatusFrame b{u32(), u32(), static_cast<uint16_t>(u32()), static_cast<uint16_t>(u32()),
                           u32(), u32(), u32(), u32(), static_cast<uint16_t>(u32())};
        size = encode_board_status(b, n, out.data(), out.size());
        break;
      }
    }
    out.resize(size);
    return out;
  }

  // Random bytes without a sync pair (lone A5 and 5A bytes plenty): the garbage cannot begin a
  // frame, and before a frame (which begins A5 5A) a last A5 makes no pair either.
  std::vector<uint8_t> clean_garbage(size_t max_len) {
    std::vector<uint8_t> g(below(max_len + 1));
    for (size_t i = 0; i < g.size(); ++i) {
      g[i] = below(8) == 0 ? (below(2) ? kSync0 : kSync1) : byte();
      while (i > 0 && g[i - 1] == kSync0 && g[i] == kSync1) g[i] = byte();
    }
    return g;
  }

  // Random bytes, sync pairs and plausible headers included.
  std::vector<uint8_t> nasty_garbage(size_t max_len) {
    std::vector<uint8_t> g = clean_garbage(max_len);
    if (below(3) == 0) {
      const uint8_t type = static_cast<uint8_t>(1 + below(kFrameTypeCount));
      const std::vector<uint8_t> header = {kSync0, kSync1, kProtocolVersion, type,
                                           static_cast<uint8_t>(payload_size(type)), 0};
      g.insert(g.begin() + static_cast<std::ptrdiff_t>(below(g.size() + 1)), header.begin(),
               header.end());
    }
    if (below(3) == 0) {
      const std::vector<uint8_t> pair = {kSync0, kSync1};
      g.insert(g.begin() + static_cast<std::ptrdiff_t>(below(g.size() + 1)), pair.begin(),
               pair.end());
    }
    return g;
  }
};

// Feeds the stream in random pieces of 1..300 bytes.
std::vector<Frame> feed_randomly(Parser& p, const std::vector<uint8_t>& stream, Generator& gen) {
  std::vector<Frame> out;
  Frame f;
  for (size_t at = 0; at < stream.size();) {
    const size_t n = std::min(stream.size() - at, 1 + gen.below(300));
    p.consume(stream.data() + at, n, f, [&](const Frame& got) { out.push_back(got); });
    EXPECT_TRUE(conserved(p));
    at += n;
  }
  return out;
}

TEST(LinkParserRandom, GoodFramesInGarbageWithoutSyncAllRecoveredAndCountersExact) {
  for (const uint64_t seed : {1u, 2u, 3u, 4u, 5u}) {
    Generator gen(seed);
    std::vector<uint8_t> stream;
    std::vector<std::vector<uint8_t>> sent;
    size_t garbage = 0;
    for (int i = 0; i < 3000; ++i) {
      const auto g = gen.clean_garbage(40);
      ASSERT_FALSE(has_sync_pair(g));
      garbage += g.size();
      append(stream, g);
      sent.push_back(gen.frame());
      append(stream, sent.back());
    }
    Parser p;
    const auto got = feed_randomly(p, stream, gen);
    ASSERT_EQ(got.size(), sent.size()) << "seed " << seed;
    for (size_t i = 0; i < sent.size(); ++i) ASSERT_EQ(wire_of(got[i]), sent[i]) << i;
    const ParserStats& s = p.stats();
    EXPECT_EQ(s.frames_ok, sent.size());
    EXPECT_EQ(s.bytes_discarded, garbage);
    EXPECT_EQ(s.bytes_in_frames + garbage, stream.size());
    EXPECT_EQ(s.errors(), 0u);
    EXPECT_EQ(s.sequence_gaps, (std::array<uint64_t, kFrameTypeCount>{}));  // wraps included
    EXPECT_EQ(s.frames_by_type[0] + s.frames_by_type[1] + s.frames_by_type[2], sent.size());
    EXPECT_EQ(p.buffered(), 0u);
  }
}

TEST(LinkParserRandom, GoodFramesSurviveCorruptedTruncatedFramesAndFalseSyncs) {
  for (const uint64_t seed : {11u, 12u, 13u, 14u, 15u}) {
    Generator gen(seed);
    std::vector<uint8_t> stream;
    std::vector<std::vector<uint8_t>> sent;
    uint64_t corrupted_after_sync = 0;
    for (int i = 0; i < 3000; ++i) {
      append(stream, gen.nasty_garbage(30));
      auto f = gen.frame();
      switch (gen.below(10)) {
        case 0: {  // one corrupted byte: never passes the CRC
          const size_t pos = gen.below(f.size());
          f[pos] = static_cast<uint8_t>(f[pos] ^ (1 + gen.below(255)));
          if (pos >= 2) ++corrupted_after_sync;
          append(stream, f);
          break;
        }
        case 1:  // truncated
          stream.insert(stream.end(), f.begin(),
                        f.begin() + static_cast<std::ptrdiff_t>(1 + gen.below(f.size() - 1)));
          break;
        default:
          sent.push_back(f);
          append(stream, f);
      }
    }
    Parser p;
    auto got = feed_randomly(p, stream, gen);
    // Whatever is still waiting at the end is a partial frame to give up.
    Frame f;
    while (p.drop_partial())
      while (p.next(f)) got.push_back(f);
    ASSERT_EQ(got.size(), sent.size()) << "seed " << seed;
    for (size_t i = 0; i < sent.size(); ++i) ASSERT_EQ(wire_of(got[i]), sent[i]) << i;
    const ParserStats& s = p.stats();
    EXPECT_GE(s.errors(), corrupted_after_sync);
    EXPECT_EQ(p.buffered(), 0u);
    EXPECT_EQ(s.bytes_in_frames + s.bytes_discarded, stream.size());
    // Lost and truncated frames show up as gaps (at most one per frame not received).
    uint64_t gaps = 0;
    for (const uint64_t g : s.sequence_gaps) gaps += g;
    EXPECT_GT(gaps, 0u);
    EXPECT_LE(gaps, 3000u - sent.size());
  }
}

}  // namespace
}  // namespace exo::link
