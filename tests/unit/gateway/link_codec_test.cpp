// Encoding and decoding of whole frames (PROTOCOL.md, "Frame" and the payload tables): the
// example frames of PROTOCOL.md byte for byte (written by tests/fuzz/make_corpus.py, an
// independent implementation), round trips with edge values, short buffers, check_frame.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "exo/gateway/link_protocol.hpp"

namespace exo::link {
namespace {

std::vector<uint8_t> hex(const std::string& text) {
  std::vector<uint8_t> out;
  for (size_t i = 0; i + 1 < text.size(); i += 3)
    out.push_back(static_cast<uint8_t>(std::stoul(text.substr(i, 2), nullptr, 16)));
  return out;
}

// The example frames of PROTOCOL.md (make_corpus.py --print-examples).
const char* kSensorExample =
    "A5 5A 01 01 30 00 E8 03 00 00 40 42 0F 00 50 C3 00 00 C0 D4 01 00 3A 62 00 00 F0 D8 FF FF "
    "2C 01 00 00 60 F0 FF FF 39 30 00 00 78 00 AC FE 38 00 F9 FF 04 00 E7 03 00 00 9C 01 69 EA";
const char* kCommandExample =
    "A5 5A 01 02 0F 00 07 00 00 00 E8 03 00 00 01 2C CF FF FF 98 3A 00 00 01 00 41 38";
const char* kBoardStatusExample =
    "A5 5A 01 03 1E 00 01 00 00 00 80 EE 36 00 40 42 0F 00 02 01 88 13 40 E2 01 00 03 00 00 00 "
    "01 00 00 00 4D 00 00 00 00 00 38 0B";

SensorFrame example_sensor() {
  SensorFrame s;
  s.board_time_us = 1'000'000;
  s.knee_angle_10urad = 50'000;   // 0.5 rad
  s.gear_angle_10urad = 120'000;  // 1.2 rad
  s.motor_position_counts = 25'146;
  s.motor_velocity_counts_s = -10'000;
  s.spring_deflection_counts = 300;
  s.stiffness_motor_counts = -4'000;
  s.plate_displacement_um = 12'345;
  s.emg_uv = {120, -340, 56, -7};
  s.status = kStatusMotorTorqueOff;
  s.last_command_seq = 999;
  s.command_latency_us = 412;
  return s;
}

CommandFrame example_command() {
  CommandFrame c;
  c.answers_sensor_seq = 1000;
  c.motor_mode = kMotorModeTorque;
  c.torque_ref_mnm = -12'500;
  c.stiffness_setpoint_um = 15'000;
  c.flags = kCommandStiffnessValid;
  return c;
}

BoardStatusFrame example_board_status() {
  BoardStatusFrame b;
  b.uptime_ms = 3'600'000;
  b.board_time_us = 1'000'000;
  b.firmware_version = 0x0102;
  b.watchdog_timeout_us = 5'000;
  b.rx_frames_ok = 123'456;
  b.rx_crc_errors = 3;
  b.rx_framing_errors = 1;
  b.rx_bytes_discarded = 77;
  b.status = 0;
  return b;
}

std::vector<uint8_t> encoded_sensor(const SensorFrame& s, uint32_t seq) {
  std::vector<uint8_t> out(kSensorFrameSize);
  EXPECT_EQ(encode_sensor(s, seq, out.data(), out.size()), kSensorFrameSize);
  return out;
}

TEST(LinkCodec, FrameSizes) {
  EXPECT_EQ(kSensorFrameSize, 60u);
  EXPECT_EQ(kCommandFrameSize, 27u);
  EXPECT_EQ(kBoardStatusFrameSize, 42u);
  EXPECT_EQ(kMaxFrameSize, 76u);
  EXPECT_EQ(payload_size(0), 0u);
  EXPECT_EQ(payload_size(4), 0u);
  EXPECT_EQ(payload_size(1), kSensorPayloadSize);
}

TEST(LinkCodec, SensorExampleBytes) {
  EXPECT_EQ(encoded_sensor(example_sensor(), 1000), hex(kSensorExample));
}

TEST(LinkCodec, CommandExampleBytes) {
  std::vector<uint8_t> out(kCommandFrameSize);
  ASSERT_EQ(encode_command(example_command(), 7, out.data(), out.size()), kCommandFrameSize);
  EXPECT_EQ(out, hex(kCommandExample));
}

TEST(LinkCodec, BoardStatusExampleBytes) {
  std::vector<uint8_t> out(kBoardStatusFrameSize);
  ASSERT_EQ(encode_board_status(example_board_status(), 1, out.data(), out.size()),
            kBoardStatusFrameSize);
  EXPECT_EQ(out, hex(kBoardStatusExample));
}

TEST(LinkCodec, ExamplesDecode) {
  Frame f;
  const auto s = hex(kSensorExample);
  ASSERT_TRUE(decode_frame(s.data(), s.size(), f));
  EXPECT_EQ(f.type, FrameType::Sensor);
  EXPECT_EQ(f.seq, 1000u);
  EXPECT_EQ(f.sensor, example_sensor());
  EXPECT_EQ(f.command, CommandFrame{});
  EXPECT_EQ(f.wire_size, s.size());
  EXPECT_TRUE(std::equal(s.begin(), s.end(), f.wire.begin()));

  const auto c = hex(kCommandExample);
  ASSERT_TRUE(decode_frame(c.data(), c.size(), f));
  EXPECT_EQ(f.type, FrameType::Command);
  EXPECT_EQ(f.seq, 7u);
  EXPECT_EQ(f.command, example_command());
  EXPECT_EQ(f.sensor, SensorFrame{});  // the previous payload does not linger

  const auto b = hex(kBoardStatusExample);
  ASSERT_TRUE(decode_frame(b.data(), b.size(), f));
  EXPECT_EQ(f.type, FrameType::BoardStatus);
  EXPECT_EQ(f.board_status, example_board_status());
}

TEST(LinkCodec, SensorRoundTripEdgeValues) {
  constexpr int32_t kMin = std::numeric_limits<int32_t>::min();
  constexpr int32_t kMax = std::numeric_limits<int32_t>::max();
  constexpr int16_t kMin16 = std::numeric_limits<int16_t>::min();
  constexpr int16_t kMax16 = std::numeric_limits<int16_t>::max();
  SensorFrame lo{0, kMin, kMin, kMin, kMin, kMin, kMin, kMin, {kMin16, kMin16, kMin16, kMin16},
                 0, 0, 0};
  SensorFrame hi{0xFFFFFFFFu, kMax, kMax, kMax, kMax, kMax, kMax, kMax,
                 {kMax16, kMax16, kMax16, kMax16}, 0xFFFF, 0xFFFFFFFFu, 0xFFFF};
  SensorFrame mixed{1, -1, 1, -1, 1, -1, 1, -1, {-1, 0, 1, -2}, kStatusKnownMask, 1, 1};
  for (const SensorFrame& s : {lo, hi, mixed, SensorFrame{}})
    for (const uint32_t seq : {0u, 1u, 0x7FFFFFFFu, 0xFFFFFFFFu}) {
      const auto bytes = encoded_sensor(s, seq);
      Frame f;
      ASSERT_TRUE(decode_frame(bytes.data(), bytes.size(), f));
      EXPECT_EQ(f.type, FrameType::Sensor);
      EXPECT_EQ(f.seq, seq);
      EXPECT_EQ(f.sensor, s);
      std::vector<uint8_t> again(kMaxFrameSize);
      ASSERT_EQ(encode(f, again.data(), again.size()), kSensorFrameSize);
      again.resize(kSensorFrameSize);
      EXPECT_EQ(again, bytes);
    }
}

TEST(LinkCodec, CommandRoundTripEdgeValues) {
  constexpr int32_t kMin = std::numeric_limits<int32_t>::min();
  constexpr int32_t kMax = std::numeric_limits<int32_t>::max();
  // The codec carries any mode byte; refusing an unknown mode is the board's decision.
  for (const CommandFrame& c : {CommandFrame{0, 0, kMin, kMin, 0},
                                CommandFrame{0xFFFFFFFFu, 0xFF, kMax, kMax, 0xFFFF},
                                CommandFrame{5, kMotorModeTorque, -1, 1, kCommandKnownMask}}) {
    uint8_t bytes[kCommandFrameSize];
    ASSERT_EQ(encode_command(c, 0xFFFFFFFEu, bytes, sizeof bytes), kCommandFrameSize);
    Frame f;
    ASSERT_TRUE(decode_frame(bytes, sizeof bytes, f));
    EXPECT_EQ(f.type, FrameType::Command);
    EXPECT_EQ(f.seq, 0xFFFFFFFEu);
    EXPECT_EQ(f.command, c);
  }
}

TEST(LinkCodec, BoardStatusRoundTripEdgeValues) {
  for (const BoardStatusFrame& b :
       {BoardStatusFrame{}, BoardStatusFrame{0xFFFFFFFFu, 0xFFFFFFFFu, 0xFFFF, 0xFFFF, 0xFFFFFFFFu,
                                             0xFFFFFFFFu, 0xFFFFFFFFu, 0xFFFFFFFFu, 0xFFFF}}) {
    uint8_t bytes[kBoardStatusFrameSize];
    ASSERT_EQ(encode_board_status(b, 3, bytes, sizeof bytes), kBoardStatusFrameSize);
    Frame f;
    ASSERT_TRUE(decode_frame(bytes, sizeof bytes, f));
    EXPECT_EQ(f.board_status, b);
  }
}

TEST(LinkCodec, ShortBufferWritesNothing) {
  std::vector<uint8_t> out(kSensorFrameSize, 0xEE);
  EXPECT_EQ(encode_sensor(example_sensor(), 1, out.data(), kSensorFrameSize - 1), 0u);
  EXPECT_EQ(out, std::vector<uint8_t>(kSensorFrameSize, 0xEE));
  EXPECT_EQ(encode_sensor(example_sensor(), 1, nullptr, 1000), 0u);
  EXPECT_EQ(encode_command(example_command(), 1, out.data(), kCommandFrameSize - 1), 0u);
  EXPECT_EQ(encode_board_status(example_board_status(), 1, out.data(), 10), 0u);
  Frame bad;
  bad.type = static_cast<FrameType>(9);
  EXPECT_EQ(encode(bad, out.data(), out.size()), 0u);
}

TEST(LinkCodec, CheckFrameVerdicts) {
  const auto good = hex(kCommandExample);
  size_t size = 0;
  EXPECT_EQ(check_frame(good.data(), good.size(), size), FrameCheck::Ok);
  EXPECT_EQ(size, kCommandFrameSize);
  // Every prefix is a valid beginning; the size is known from the length field on.
  for (size_t n = 0; n < good.size(); ++n) {
    EXPECT_EQ(check_frame(good.data(), n, size), FrameCheck::NeedMore) << n;
    EXPECT_EQ(size, n >= 6 ? kCommandFrameSize : 0u) << n;
  }
  auto bad = good;
  bad[0] = 0x00;
  EXPECT_EQ(check_frame(bad.data(), bad.size(), size), FrameCheck::NoSync);
  bad = good;
  bad[1] = 0xA5;
  EXPECT_EQ(check_frame(bad.data(), bad.size(), size), FrameCheck::NoSync);
  bad = good;
  bad[2] = 2;  // a future version
  EXPECT_EQ(check_frame(bad.data(), 3, size), FrameCheck::BadHeader);  // decided at once
  bad = good;
  bad[3] = 0;
  EXPECT_EQ(check_frame(bad.data(), 4, size), FrameCheck::BadHeader);
  bad = good;
  bad[4] = static_cast<uint8_t>(kMaxPayloadSize + 1);
  EXPECT_EQ(check_frame(bad.data(), 6, size), FrameCheck::BadLength);
  bad = good;
  bad[4] = static_cast<uint8_t>(kSensorPayloadSize);  // a length, but not a command's
  EXPECT_EQ(check_frame(bad.data(), bad.size(), size), FrameCheck::BadLength);
  bad = good;
  bad[5] = 1;  // 256 + 15
  EXPECT_EQ(check_frame(bad.data(), bad.size(), size), FrameCheck::BadLength);
  bad = good;
  bad[12] ^= 0x01;
  EXPECT_EQ(check_frame(bad.data(), bad.size(), size), FrameCheck::BadCrc);
  bad = good;
  bad.back() ^= 0x80;
  EXPECT_EQ(check_frame(bad.data(), bad.size(), size), FrameCheck::BadCrc);
  // decode_frame wants exactly one whole frame.
  Frame f;
  auto longer = good;
  longer.push_back(0);
  EXPECT_FALSE(decode_frame(longer.data(), longer.size(), f));
  EXPECT_FALSE(decode_frame(good.data(), good.size() - 1, f));
  EXPECT_FALSE(decode_frame(nullptr, 0, f));
}

}  // namespace
}  // namespace exo::link
