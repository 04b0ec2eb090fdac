// Encoding, unit conversion and parsing never touch the heap (Drake-style allocation counting).
#include <gtest/gtest.h>

#include "allocation_counter.hpp"

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "exo/gateway/link_protocol.hpp"

namespace exo::link {
namespace {

std::vector<int>* volatile g_escape = nullptr;  // keeps the probe allocation from being elided

TEST(LinkNoAlloc, CounterWorks) {
  long counted = 0;
  {
    exo::test::AllocationScope scope;
    g_escape = new std::vector<int>(10);
    counted = scope.count();
  }
  delete g_escape;
  EXPECT_GE(counted, 1);
}

TEST(LinkNoAlloc, EncodeConvertParseDoNotAllocate) {
  std::array<uint8_t, 4096> stream{};
  Parser parser;
  Frame frame;
  const Scales scales;
  double sink = 0.0;
  uint64_t frames = 0;
  long counted = 0;
  {
    exo::test::AllocationScope scope;
    for (uint32_t cycle = 0; cycle < 2000; ++cycle) {
      SensorSample in;
      in.board_time_us = cycle * 1000;
      in.knee_angle_rad = 0.5 + 0.4 * std::sin(cycle * 1e-3);
      in.motor_angle_rad = in.knee_angle_rad + 0.01;
      in.emg_mv = {0.1, 0.2, 40.0, std::nan("")};  // saturated and refused samples too
      if (cycle % 2) in.emg_mv[3] = -0.3;
      SensorFrame wire;
      sensor_to_wire(in, scales, wire);
      Command command{cycle, kMotorModeTorque, 12.5 * std::cos(cycle * 1e-3), 0.01, 0};
      CommandFrame cwire;
      command_to_wire(command, cwire);

      size_t n = encode_sensor(wire, cycle, stream.data(), stream.size());
      n += encode_command(cwire, cycle, stream.data() + n, stream.size() - n);
      n += encode_board_status(BoardStatusFrame{}, cycle, stream.data() + n, stream.size() - n);
      stream[n++] = 0xA5;  // garbage and a false sync
      stream[n++] = 0x5A;
      stream[n++] = 0x01;
      if (cycle % 7 == 0) stream[10] = static_cast<uint8_t>(stream[10] ^ 0xFFu);  // a CRC error

      parser.consume(stream.data(), n, frame, [&](const Frame& f) {
        ++frames;
        if (f.type == FrameType::Sensor) sink += sensor_from_wire(f.sensor, scales).knee_angle_rad;
        if (f.type == FrameType::Command) sink += command_from_wire(f.command).torque_ref_nm;
      });
      if (cycle % 100 == 0) parser.drop_partial();
    }
    counted = scope.count();
  }
  EXPECT_EQ(counted, 0);
  EXPECT_GT(frames, 4000u);
  EXPECT_TRUE(std::isfinite(sink));
}

}  // namespace
}  // namespace exo::link
