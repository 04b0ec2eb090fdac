// Frames and streams shared by the link parser tests.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "exo/gateway/link_protocol.hpp"

namespace exo::link::test {

// A sensor frame whose bytes hold no 0xA5 or 0x5A besides the sync pair (for seq < 256, checked
// by the tests), so a single corrupted byte cannot make a second sync pair.
inline SensorFrame sample_sensor(uint32_t seq) {
  SensorFrame s;
  s.board_time_us = 1'000 * seq;
  s.knee_angle_10urad = 50'000;
  s.gear_angle_10urad = -20'000;
  s.motor_position_counts = 25'146;
  s.motor_velocity_counts_s = -10'000;
  s.spring_deflection_counts = 300;
  s.stiffness_motor_counts = -4'000;
  s.plate_displacement_um = 12'345;
  s.emg_uv = {120, -340, 56, -7};
  s.status = kStatusMotorTorqueOff;
  s.last_command_seq = seq - 1;
  s.command_latency_us = 412;
  return s;
}

inline CommandFrame sample_command(uint32_t answers) {
  return CommandFrame{answers, kMotorModeTorque, -12'500, 15'000, kCommandStiffnessValid};
}

inline BoardStatusFrame sample_board_status() {
  return BoardStatusFrame{3'600'000, 1'000'000, 0x0102, 5'000, 1'234, 3, 1, 77, 0};
}

inline std::vector<uint8_t> sensor_bytes(uint32_t seq) {
  std::vector<uint8_t> out(kSensorFrameSize);
  out.resize(encode_sensor(sample_sensor(seq), seq, out.data(), out.size()));
  return out;
}
inline std::vector<uint8_t> command_bytes(uint32_t seq) {
  std::vector<uint8_t> out(kCommandFrameSize);
  out.resize(encode_command(sample_command(seq), seq, out.data(), out.size()));
  return out;
}
inline std::vector<uint8_t> board_status_bytes(uint32_t seq) {
  std::vector<uint8_t> out(kBoardStatusFrameSize);
  out.resize(encode_board_status(sample_board_status(), seq, out.data(), out.size()));
  return out;
}

inline void append(std::vector<uint8_t>& to, const std::vector<uint8_t>& bytes) {
  to.insert(to.end(), bytes.begin(), bytes.end());
}

// Whether a sync pair occurs anywhere in bytes[from, end).
inline bool has_sync_pair(const std::vector<uint8_t>& bytes, size_t from = 0) {
  for (size_t i = from; i + 1 < bytes.size(); ++i)
    if (bytes[i] == kSync0 && bytes[i + 1] == kSync1) return true;
  return false;
}

// Feeds bytes in pieces of `chunk` bytes (0 = all at once) and returns every frame.
inline std::vector<Frame> parse(Parser& parser, const std::vector<uint8_t>& bytes,
                                size_t chunk = 0) {
  std::vector<Frame> frames;
  Frame f;
  const size_t step = chunk == 0 ? bytes.size() : chunk;
  for (size_t at = 0; at < bytes.size(); at += step) {
    const size_t n = std::min(step, bytes.size() - at);
    parser.consume(bytes.data() + at, n, f, [&](const Frame& got) { frames.push_back(got); });
  }
  return frames;
}

inline std::vector<uint8_t> wire_of(const Frame& f) {
  return std::vector<uint8_t>(f.wire.begin(),
                              f.wire.begin() + static_cast<std::ptrdiff_t>(f.wire_size));
}

// bytes_received == bytes_in_frames + bytes_discarded + buffered()
inline bool conserved(const Parser& p) {
  const ParserStats& s = p.stats();
  return s.bytes_received == s.bytes_in_frames + s.bytes_discarded + p.buffered();
}

}  // namespace exo::link::test
