// The incremental parser (PROTOCOL.md, "Receiving and resynchronising"): frames split at every
// byte, garbage before and between frames, a corrupted byte in every position, false sync pairs,
// bad lengths, truncated frames, idle links, sequence gaps, a full buffer, and the counters.
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "exo/gateway/link_protocol.hpp"
#include "link_test_frames.hpp"

namespace exo::link {
namespace {

using test::append;
using test::board_status_bytes;
using test::command_bytes;
using test::conserved;
using test::has_sync_pair;
using test::parse;
using test::sensor_bytes;
using test::wire_of;

constexpr size_t kSensor = type_index(FrameType::Sensor);
constexpr size_t kCommand = type_index(FrameType::Command);
constexpr size_t kBoardStatus = type_index(FrameType::BoardStatus);

// Sensor 1, command 1, board status 1, sensor 2, command 2.
std::vector<uint8_t> mixed_stream() {
  std::vector<uint8_t> s;
  append(s, sensor_bytes(1));
  append(s, command_bytes(1));
  append(s, board_status_bytes(1));
  append(s, sensor_bytes(2));
  append(s, command_bytes(2));
  return s;
}

void expect_mixed(const std::vector<Frame>& frames) {
  ASSERT_EQ(frames.size(), 5u);
  EXPECT_EQ(frames[0].type, FrameType::Sensor);
  EXPECT_EQ(frames[0].sensor, test::sample_sensor(1));
  EXPECT_EQ(frames[1].type, FrameType::Command);
  EXPECT_EQ(frames[1].command, test::sample_command(1));
  EXPECT_EQ(frames[2].type, FrameType::BoardStatus);
  EXPECT_EQ(frames[2].board_status, test::sample_board_status());
  EXPECT_EQ(frames[3].seq, 2u);
  EXPECT_EQ(frames[4].seq, 2u);
  EXPECT_EQ(wire_of(frames[3]), sensor_bytes(2));
}

TEST(LinkParser, TestFramesHoldNoSecondSyncByte) {
  for (const auto& f : {sensor_bytes(1), sensor_bytes(2), sensor_bytes(3), command_bytes(1),
                        board_status_bytes(1)})
    for (size_t i = 2; i < f.size(); ++i)
      ASSERT_TRUE(f[i] != kSync0 && f[i] != kSync1) << "byte " << i;
}

TEST(LinkParser, WholeStream) {
  Parser p;
  expect_mixed(parse(p, mixed_stream()));
  const ParserStats& s = p.stats();
  EXPECT_EQ(s.frames_ok, 5u);
  EXPECT_EQ(s.frames_by_type[kSensor], 2u);
  EXPECT_EQ(s.frames_by_type[kCommand], 2u);
  EXPECT_EQ(s.frames_by_type[kBoardStatus], 1u);
  EXPECT_EQ(s.bytes_in_frames, mixed_stream().size());
  EXPECT_EQ(s.bytes_discarded, 0u);
  EXPECT_EQ(s.errors(), 0u);
  EXPECT_EQ(s.sequence_gaps, (std::array<uint64_t, kFrameTypeCount>{}));
  EXPECT_EQ(p.buffered(), 0u);
  EXPECT_TRUE(conserved(p));
}

TEST(LinkParser, OneByteAtATimeEachFrameOnItsLastByte) {
  const auto stream = mixed_stream();
  Parser p;
  std::vector<Frame> frames;
  std::vector<size_t> completed_at;
  Frame f;
  for (size_t i = 0; i < stream.size(); ++i) {
    ASSERT_EQ(p.feed(&stream[i], 1), 1u);
    while (p.next(f)) {
      frames.push_back(f);
      completed_at.push_back(i + 1);
    }
    ASSERT_TRUE(conserved(p));
  }
  expect_mixed(frames);
  const std::vector<size_t> ends = {60, 87, 129, 189, 216};
  EXPECT_EQ(completed_at, ends);
  EXPECT_EQ(p.stats().errors(), 0u);
}

TEST(LinkParser, SplitAtEveryByteBoundary) {
  const auto stream = mixed_stream();
  for (size_t split = 0; split <= stream.size(); ++split) {
    Parser p;
    std::vector<Frame> frames;
    Frame f;
    auto on = [&](const Frame& got) { frames.push_back(got); };
    p.consume(stream.data(), split, f, on);
    p.consume(stream.data() + split, stream.size() - split, f, on);
    expect_mixed(frames);
    EXPECT_EQ(p.stats().errors(), 0u) << split;
    EXPECT_EQ(p.stats().bytes_discarded, 0u) << split;
  }
}

TEST(LinkParser, EveryChunkSize) {
  const auto stream = mixed_stream();
  for (size_t chunk = 1; chunk <= stream.size(); ++chunk) {
    Parser p;
    expect_mixed(parse(p, stream, chunk));
    EXPECT_EQ(p.stats().errors(), 0u);
  }
}

TEST(LinkParser, GarbageBeforeAndBetweenFrames) {
  // Garbage without a sync pair, lone sync bytes and a reversed pair included.
  const std::vector<uint8_t> g1 = {0x00, 0xFF, 0xA5, 0x01, 0x5A, 0x5A, 0xA5};
  const std::vector<uint8_t> g2 = {0x5A, 0xA5, 0x13, 0x37};
  const std::vector<uint8_t> g3 = {0xA5, 0xA5, 0xA5};
  std::vector<uint8_t> s;
  append(s, g1);
  append(s, sensor_bytes(1));
  append(s, g2);
  append(s, command_bytes(1));
  append(s, board_status_bytes(1));
  append(s, g3);
  append(s, sensor_bytes(2));
  append(s, command_bytes(2));
  for (const size_t chunk : {size_t{0}, size_t{1}, size_t{5}}) {
    Parser p;
    expect_mixed(parse(p, s, chunk));
    EXPECT_EQ(p.stats().bytes_discarded, g1.size() + g2.size() + g3.size());
    EXPECT_EQ(p.stats().errors(), 0u);
    EXPECT_TRUE(conserved(p));
  }
}

TEST(LinkParser, GarbageOnlyIsDiscardedAtOnceButALastSyncByteWaits) {
  Parser p;
  Frame f;
  const std::vector<uint8_t> g = {1, 2, 3, 0x5A, 0xA5, 9, 0xA5};
  p.feed(g.data(), g.size());
  EXPECT_FALSE(p.next(f));
  EXPECT_EQ(p.buffered(), 1u);  // the last 0xA5 may begin a frame
  EXPECT_EQ(p.stats().bytes_discarded, g.size() - 1);
  EXPECT_TRUE(conserved(p));
}

TEST(LinkParser, CorruptedByteInEveryPosition) {
  const auto before = sensor_bytes(1);
  const auto good = sensor_bytes(2);
  const auto after = sensor_bytes(3);
  for (size_t pos = 0; pos < good.size(); ++pos)
    for (const unsigned flip : {0x01u, 0x10u, 0x80u, 0xFFu}) {
      auto bad = good;
      bad[pos] = static_cast<uint8_t>(bad[pos] ^ flip);
      std::vector<uint8_t> s = before;
      append(s, bad);
      append(s, after);
      Parser p;
      const auto frames = parse(p, s);
      ASSERT_EQ(frames.size(), 2u) << "pos " << pos << " flip " << flip;
      EXPECT_EQ(wire_of(frames[0]), before);
      EXPECT_EQ(wire_of(frames[1]), after);
      const ParserStats& st = p.stats();
      EXPECT_EQ(st.bytes_discarded, bad.size());
      // A broken sync pair is garbage, a broken version or type a header error, a broken length
      // a length error, anything else a CRC error: exactly one error per bad frame.
      if (pos < 2) {
        EXPECT_EQ(st.errors(), 0u) << pos;
      } else if (pos < 4) {
        EXPECT_EQ(st.header_errors, 1u) << pos;
        EXPECT_EQ(st.errors(), 1u) << pos;
      } else if (pos < 6) {
        EXPECT_EQ(st.length_errors, 1u) << pos;
        EXPECT_EQ(st.errors(), 1u) << pos;
      } else {
        EXPECT_EQ(st.crc_errors, 1u) << pos;
        EXPECT_EQ(st.errors(), 1u) << pos;
      }
      EXPECT_EQ(st.sequence_gaps[kSensor], 1u);  // seq 2 is missing
      EXPECT_TRUE(conserved(p));
    }
}

TEST(LinkParser, TypeChangedToAnotherTypeIsALengthError) {
  auto bad = sensor_bytes(1);
  bad[3] = static_cast<uint8_t>(FrameType::Command);  // a sensor frame's length on a command
  std::vector<uint8_t> s = bad;
  append(s, command_bytes(1));
  Parser p;
  const auto frames = parse(p, s);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].type, FrameType::Command);
  EXPECT_EQ(p.stats().length_errors, 1u);
  EXPECT_EQ(p.stats().header_errors, 0u);
}

TEST(LinkParser, UnknownVersionOrTypeIsAHeaderError) {
  for (const size_t pos : {size_t{2}, size_t{3}}) {
    for (const uint8_t value : {uint8_t{0}, uint8_t{4}, uint8_t{0xFF}}) {
      auto bad = sensor_bytes(1);
      bad[pos] = value;
      std::vector<uint8_t> s = bad;
      append(s, sensor_bytes(2));
      Parser p;
      const auto frames = parse(p, s);
      ASSERT_EQ(frames.size(), 1u);
      EXPECT_EQ(frames[0].seq, 2u);
      EXPECT_EQ(p.stats().header_errors, 1u);
    }
  }
}

TEST(LinkParser, FalseSyncInsideGarbage) {
  // A plausible sensor header in the garbage: the parser waits for the 60 bytes it claims, the
  // CRC fails, and the search resumes after its first byte, where it finds the real frame.
  std::vector<uint8_t> s = {0x11, 0x22, 0xA5, 0x5A, 0x01, 0x01, 0x30, 0x00, 0x01, 0x02, 0x03};
  const size_t garbage = s.size();
  append(s, sensor_bytes(1));
  append(s, command_bytes(1));
  Parser p;
  const auto frames = parse(p, s);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(wire_of(frames[0]), sensor_bytes(1));
  EXPECT_EQ(frames[1].type, FrameType::Command);
  EXPECT_EQ(p.stats().crc_errors, 1u);
  EXPECT_EQ(p.stats().bytes_discarded, garbage);
}

TEST(LinkParser, FalseSyncThatCannotCompleteYetDelaysOnlyUntilItsLengthArrived) {
  // The false header claims 60 bytes; with only a command behind it the parser waits...
  std::vector<uint8_t> s = {0xA5, 0x5A, 0x01, 0x01, 0x30, 0x00};
  append(s, command_bytes(1));
  Parser p;
  EXPECT_TRUE(parse(p, s).empty());
  // ...until more bytes come (the next command), then both commands come out.
  const auto frames = parse(p, command_bytes(2));
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].seq, 1u);
  EXPECT_EQ(frames[1].seq, 2u);
  EXPECT_EQ(p.stats().crc_errors, 1u);
}

TEST(LinkParser, LengthAboveMaxIsRejectedWithoutWaitingForIt) {
  for (const uint16_t length : {uint16_t{kMaxPayloadSize + 1}, uint16_t{0x00FF}, uint16_t{0xFFFF},
                                uint16_t{kMaxPayloadSize}, uint16_t{0}}) {
    std::vector<uint8_t> s = {0xA5, 0x5A, 0x01, 0x01, static_cast<uint8_t>(length & 0xFF),
                              static_cast<uint8_t>(length >> 8)};
    append(s, command_bytes(1));  // 27 bytes: less than any of the lengths above
    Parser p;
    const auto frames = parse(p, s);
    ASSERT_EQ(frames.size(), 1u) << length;
    EXPECT_EQ(frames[0].type, FrameType::Command);
    EXPECT_EQ(p.stats().length_errors, 1u);
    EXPECT_EQ(p.stats().bytes_discarded, 6u);
  }
}

TEST(LinkParser, TruncatedFrameFollowedByAGoodOne) {
  const auto full = sensor_bytes(1);
  for (size_t m = 1; m < full.size(); ++m) {
    std::vector<uint8_t> s(full.begin(), full.begin() + static_cast<std::ptrdiff_t>(m));
    append(s, sensor_bytes(2));
    for (const size_t chunk : {size_t{0}, size_t{1}}) {
      Parser p;
      const auto frames = parse(p, s, chunk);
      ASSERT_EQ(frames.size(), 1u) << "truncated after " << m;
      EXPECT_EQ(frames[0].seq, 2u);
      EXPECT_EQ(p.stats().bytes_discarded, m);
      EXPECT_LE(p.stats().errors(), 1u);
      EXPECT_EQ(p.stats().errors(), m >= 2 ? 1u : 0u) << m;
      EXPECT_EQ(p.buffered(), 0u);
    }
  }
}

TEST(LinkParser, DropPartialOnAnIdleLink) {
  // A truncated sensor frame (10 of 60 bytes) then a whole command, then silence: the command
  // is inside the sensor frame's claimed length, so it waits until the partial frame is given up.
  const auto sensor = sensor_bytes(1);
  std::vector<uint8_t> s(sensor.begin(), sensor.begin() + 10);
  append(s, command_bytes(1));
  Parser p;
  Frame f;
  EXPECT_TRUE(parse(p, s).empty());
  EXPECT_TRUE(p.drop_partial());
  ASSERT_TRUE(p.next(f));
  EXPECT_EQ(f.type, FrameType::Command);
  EXPECT_FALSE(p.next(f));
  EXPECT_EQ(p.stats().truncated_frames, 1u);
  EXPECT_EQ(p.stats().bytes_discarded, 10u);
  EXPECT_EQ(p.stats().errors(), 0u);
  EXPECT_EQ(p.buffered(), 0u);
  EXPECT_FALSE(p.drop_partial());  // nothing left
}

TEST(LinkParser, DropPartialKeepsACompleteFrame) {
  Parser p;
  Frame f;
  const auto c = command_bytes(1);
  p.feed(c.data(), c.size());
  EXPECT_FALSE(p.drop_partial());  // a whole frame is not partial
  ASSERT_TRUE(p.next(f));
  EXPECT_EQ(f.type, FrameType::Command);
  p.feed(c.data(), 1);  // a lone first sync byte
  EXPECT_TRUE(p.drop_partial());
  EXPECT_EQ(p.buffered(), 0u);
  EXPECT_EQ(p.stats().truncated_frames, 1u);
}

TEST(LinkParser, SequenceGapsPerType) {
  std::vector<uint8_t> s;
  for (const uint32_t seq : {1u, 2u, 3u, 5u, 6u}) {  // one gap
    append(s, sensor_bytes(seq));
    append(s, command_bytes(seq == 6 ? 5 : seq));  // 1 2 3 5 5: one gap, one repeat
  }
  append(s, board_status_bytes(0xFFFFFFFFu));
  append(s, board_status_bytes(0));  // wraps: no gap
  append(s, board_status_bytes(1));
  Parser p;
  EXPECT_EQ(parse(p, s).size(), 13u);
  EXPECT_EQ(p.stats().sequence_gaps[kSensor], 1u);
  EXPECT_EQ(p.stats().sequence_gaps[kCommand], 2u);
  EXPECT_EQ(p.stats().sequence_gaps[kBoardStatus], 0u);
}

TEST(LinkParser, FirstFrameOfATypeIsNoGapAndResetForgetsTheHistory) {
  Parser p;
  parse(p, sensor_bytes(100));
  EXPECT_EQ(p.stats().sequence_gaps[kSensor], 0u);
  const auto half = sensor_bytes(101);
  parse(p, std::vector<uint8_t>(half.begin(), half.begin() + 30));
  EXPECT_EQ(p.buffered(), 30u);
  p.reset();  // e.g. the board was reset: its counters restart
  EXPECT_EQ(p.buffered(), 0u);
  EXPECT_EQ(p.stats().bytes_discarded, 30u);
  parse(p, sensor_bytes(1));
  EXPECT_EQ(p.stats().sequence_gaps[kSensor], 0u);
  EXPECT_EQ(p.stats().frames_ok, 2u);
  EXPECT_TRUE(conserved(p));
}

TEST(LinkParser, FullBufferTakesPartAndNextAlwaysMakesRoom) {
  std::vector<uint8_t> s;
  for (uint32_t i = 1; i <= 40; ++i) append(s, sensor_bytes(i));  // 2400 bytes
  Parser p;
  EXPECT_EQ(p.feed(s.data(), s.size()), Parser::kBufferSize);
  EXPECT_EQ(p.feed(s.data(), s.size()), 0u);
  Frame f;
  size_t frames = 0;
  size_t at = Parser::kBufferSize;
  while (at < s.size()) {
    while (p.next(f)) ++frames;
    const size_t taken = p.feed(s.data() + at, s.size() - at);
    ASSERT_GT(taken, 0u);
    at += taken;
  }
  while (p.next(f)) ++frames;
  EXPECT_EQ(frames, 40u);
  EXPECT_EQ(p.stats().sequence_gaps[kSensor], 0u);
  EXPECT_EQ(p.stats().bytes_received, s.size());
  EXPECT_EQ(p.buffered(), 0u);
}

TEST(LinkParser, FeedIgnoresNothing) {
  Parser p;
  EXPECT_EQ(p.feed(nullptr, 10), 0u);
  const uint8_t b = 0;
  EXPECT_EQ(p.feed(&b, 0), 0u);
  EXPECT_EQ(p.stats().bytes_received, 0u);
}

}  // namespace
}  // namespace exo::link
