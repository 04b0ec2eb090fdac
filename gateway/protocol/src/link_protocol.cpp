#include "exo/gateway/link_protocol.hpp"

#include <algorithm>
#include <cstring>
#include <initializer_list>

namespace exo::link {

namespace {

// CRC-16/CCITT-FALSE, one table entry per byte value (MSB first, polynomial 0x1021).
constexpr std::array<uint16_t, 256> make_crc_table() noexcept {
  std::array<uint16_t, 256> table{};
  for (unsigned byte = 0; byte < 256; ++byte) {
    unsigned crc = byte << 8;
    for (int bit = 0; bit < 8; ++bit) crc = (crc & 0x8000u) ? (crc << 1) ^ 0x1021u : crc << 1;
    table[byte] = static_cast<uint16_t>(crc & 0xFFFFu);
  }
  return table;
}
constexpr std::array<uint16_t, 256> kCrcTable = make_crc_table();

// ---- little-endian field access ------------------------------------------------------------
void put_u8(uint8_t*& p, uint8_t v) noexcept { *p++ = v; }
void put_u16(uint8_t*& p, uint16_t v) noexcept {
  p[0] = static_cast<uint8_t>(v & 0xFFu);
  p[1] = static_cast<uint8_t>(v >> 8);
  p += 2;
}
void put_u32(uint8_t*& p, uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>((v >> (8 * i)) & 0xFFu);
  p += 4;
}
void put_i16(uint8_t*& p, int16_t v) noexcept { put_u16(p, static_cast<uint16_t>(v)); }
void put_i32(uint8_t*& p, int32_t v) noexcept { put_u32(p, static_cast<uint32_t>(v)); }

uint8_t get_u8(const uint8_t*& p) noexcept { return *p++; }
uint16_t get_u16(const uint8_t*& p) noexcept {
  const auto v = static_cast<uint16_t>(p[0] | (p[1] << 8));
  p += 2;
  return v;
}
uint32_t get_u32(const uint8_t*& p) noexcept {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(p[i]) << (8 * i);
  p += 4;
  return v;
}
// Two's complement both ways (well defined since C++20).
int16_t get_i16(const uint8_t*& p) noexcept { return static_cast<int16_t>(get_u16(p)); }
int32_t get_i32(const uint8_t*& p) noexcept { return static_cast<int32_t>(get_u32(p)); }

// ---- payloads (offsets in PROTOCOL.md) -----------------------------------------------------
void write_payload(uint8_t*& p, const SensorFrame& f) noexcept {
  put_u32(p, f.board_time_us);
  put_i32(p, f.knee_angle_10urad);
  put_i32(p, f.gear_angle_10urad);
  put_i32(p, f.motor_position_counts);
  put_i32(p, f.motor_velocity_counts_s);
  put_i32(p, f.spring_deflection_counts);
  put_i32(p, f.stiffness_motor_counts);
  put_i32(p, f.plate_displacement_um);
  for (const int16_t e : f.emg_uv) put_i16(p, e);
  put_u16(p, f.status);
  put_u32(p, f.last_command_seq);
  put_u16(p, f.command_latency_us);
}
void read_payload(const uint8_t*& p, SensorFrame& f) noexcept {
  f.board_time_us = get_u32(p);
  f.knee_angle_10urad = get_i32(p);
  f.gear_angle_10urad = get_i32(p);
  f.motor_position_counts = get_i32(p);
  f.motor_velocity_counts_s = get_i32(p);
  f.spring_deflection_counts = get_i32(p);
  f.stiffness_motor_counts = get_i32(p);
  f.plate_displacement_um = get_i32(p);
  for (int16_t& e : f.emg_uv) e = get_i16(p);
  f.status = get_u16(p);
  f.last_command_seq = get_u32(p);
  f.command_latency_us = get_u16(p);
}

void write_payload(uint8_t*& p, const CommandFrame& f) noexcept {
  put_u32(p, f.answers_sensor_seq);
  put_u8(p, f.motor_mode);
  put_i32(p, f.torque_ref_mnm);
  put_i32(p, f.stiffness_setpoint_um);
  put_u16(p, f.flags);
}
void read_payload(const uint8_t*& p, CommandFrame& f) noexcept {
  f.answers_sensor_seq = get_u32(p);
  f.motor_mode = get_u8(p);
  f.torque_ref_mnm = get_i32(p);
  f.stiffness_setpoint_um = get_i32(p);
  f.flags = get_u16(p);
}

void write_payload(uint8_t*& p, const BoardStatusFrame& f) noexcept {
  put_u32(p, f.uptime_ms);
  put_u32(p, f.board_time_us);
  put_u16(p, f.firmware_version);
  put_u16(p, f.watchdog_timeout_us);
  put_u32(p, f.rx_frames_ok);
  put_u32(p, f.rx_crc_errors);
  put_u32(p, f.rx_framing_errors);
  put_u32(p, f.rx_bytes_discarded);
  put_u16(p, f.status);
}
void read_payload(const uint8_t*& p, BoardStatusFrame& f) noexcept {
  f.uptime_ms = get_u32(p);
  f.board_time_us = get_u32(p);
  f.firmware_version = get_u16(p);
  f.watchdog_timeout_us = get_u16(p);
  f.rx_frames_ok = get_u32(p);
  f.rx_crc_errors = get_u32(p);
  f.rx_framing_errors = get_u32(p);
  f.rx_bytes_discarded = get_u32(p);
  f.status = get_u16(p);
}

template <class Payload>
size_t encode_frame(FrameType type, size_t payload_len, const Payload& payload, uint32_t seq,
                    uint8_t* out, size_t cap) noexcept {
  const size_t total = kHeaderSize + payload_len + kCrcSize;
  if (out == nullptr || cap < total) return 0;
  uint8_t* p = out;
  put_u8(p, kSync0);
  put_u8(p, kSync1);
  put_u8(p, kProtocolVersion);
  put_u8(p, static_cast<uint8_t>(type));
  put_u16(p, static_cast<uint16_t>(payload_len));
  put_u32(p, seq);
  write_payload(p, payload);
  put_u16(p, crc16_ccitt_false(out + 2, kHeaderSize - 2 + payload_len));
  return total;
}

uint16_t frame_crc(const uint8_t* frame, size_t payload_len) noexcept {
  return crc16_ccitt_false(frame + 2, kHeaderSize - 2 + payload_len);
}

// The sum of the per-field results: NotFinite wins over Saturated wins over Ok.
struct FieldResults {
  uint32_t saturated = 0;
  uint32_t not_finite = 0;
  template <class T>
  void quantize_into(double si, double wire_per_si, T& out, uint32_t bit) noexcept {
    switch (quantize(si, wire_per_si, out)) {
      case ConvertStatus::Saturated: saturated |= bit; break;
      case ConvertStatus::NotFinite: not_finite |= bit; break;
      default: break;
    }
  }
};

}  // namespace

uint16_t crc16_ccitt_false(const uint8_t* data, size_t n, uint16_t crc) noexcept {
  if (data == nullptr) return crc;
  for (size_t i = 0; i < n; ++i)
    crc = static_cast<uint16_t>((crc << 8) ^ kCrcTable[((crc >> 8) ^ data[i]) & 0xFFu]);
  return crc;
}

size_t encode_sensor(const SensorFrame& frame, uint32_t seq, uint8_t* out, size_t cap) noexcept {
  return encode_frame(FrameType::Sensor, kSensorPayloadSize, frame, seq, out, cap);
}

size_t encode_command(const CommandFrame& frame, uint32_t seq, uint8_t* out, size_t cap) noexcept {
  return encode_frame(FrameType::Command, kCommandPayloadSize, frame, seq, out, cap);
}

size_t encode_board_status(const BoardStatusFrame& frame, uint32_t seq, uint8_t* out,
                           size_t cap) noexcept {
  return encode_frame(FrameType::BoardStatus, kBoardStatusPayloadSize, frame, seq, out, cap);
}

size_t encode(const Frame& frame, uint8_t* out, size_t cap) noexcept {
  switch (frame.type) {
    case FrameType::Sensor: return encode_sensor(frame.sensor, frame.seq, out, cap);
    case FrameType::Command: return encode_command(frame.command, frame.seq, out, cap);
    case FrameType::BoardStatus:
      return encode_board_status(frame.board_status, frame.seq, out, cap);
  }
  return 0;
}

FrameCheck check_frame(const uint8_t* data, size_t n, size_t& frame_size) noexcept {
  frame_size = 0;
  if (data == nullptr || n == 0) return FrameCheck::NeedMore;
  if (data[0] != kSync0) return FrameCheck::NoSync;
  if (n < 2) return FrameCheck::NeedMore;
  if (data[1] != kSync1) return FrameCheck::NoSync;
  if (n < 3) return FrameCheck::NeedMore;
  if (data[2] != kProtocolVersion) return FrameCheck::BadHeader;
  if (n < 4) return FrameCheck::NeedMore;
  const size_t expected = payload_size(data[3]);
  if (expected == 0) return FrameCheck::BadHeader;
  if (n < 6) return FrameCheck::NeedMore;
  const size_t length = static_cast<size_t>(data[4]) | (static_cast<size_t>(data[5]) << 8);
  if (length > kMaxPayloadSize || length != expected) return FrameCheck::BadLength;
  frame_size = kHeaderSize + length + kCrcSize;
  if (n < frame_size) return FrameCheck::NeedMore;
  const uint8_t* crc_at = data + kHeaderSize + length;
  const auto received = static_cast<uint16_t>(crc_at[0] | (crc_at[1] << 8));
  return received == frame_crc(data, length) ? FrameCheck::Ok : FrameCheck::BadCrc;
}

bool decode_frame(const uint8_t* data, size_t n, Frame& out) noexcept {
  size_t size = 0;
  if (check_frame(data, n, size) != FrameCheck::Ok || size != n) return false;
  const uint8_t* p = data + 6;
  out.type = static_cast<FrameType>(data[3]);
  out.seq = get_u32(p);
  out.sensor = {};
  out.command = {};
  out.board_status = {};
  switch (out.type) {
    case FrameType::Sensor: read_payload(p, out.sensor); break;
    case FrameType::Command: read_payload(p, out.command); break;
    case FrameType::BoardStatus: read_payload(p, out.board_status); break;
  }
  std::memcpy(out.wire.data(), data, n);
  out.wire_size = n;
  return true;
}

// ---------------------------------------------------------------------------------------------
// Physical units
// ---------------------------------------------------------------------------------------------
bool valid(const Scales& s) noexcept {
  for (const double v : {s.motor_counts_per_joint_rad, s.spring_counts_per_rad,
                         s.stiffness_motor_counts_per_rad})
    if (!std::isfinite(v) || v <= 0.0) return false;
  return true;
}

ConvertResult sensor_to_wire(const SensorSample& in, const Scales& scales,
                             SensorFrame& out) noexcept {
  if (!valid(scales)) return {ConvertStatus::InvalidScale, 0};
  SensorFrame w;
  FieldResults r;
  w.board_time_us = in.board_time_us;
  r.quantize_into(in.knee_angle_rad, kAnglePerRad, w.knee_angle_10urad, kFieldKneeAngle);
  r.quantize_into(in.gear_angle_rad, kAnglePerRad, w.gear_angle_10urad, kFieldGearAngle);
  r.quantize_into(in.motor_angle_rad, scales.motor_counts_per_joint_rad, w.motor_position_counts,
                  kFieldMotorAngle);
  r.quantize_into(in.motor_velocity_rad_s, scales.motor_counts_per_joint_rad,
                  w.motor_velocity_counts_s, kFieldMotorVelocity);
  r.quantize_into(in.spring_deflection_rad, scales.spring_counts_per_rad,
                  w.spring_deflection_counts, kFieldSpringDeflection);
  r.quantize_into(in.stiffness_motor_angle_rad, scales.stiffness_motor_counts_per_rad,
                  w.stiffness_motor_counts, kFieldStiffnessMotorAngle);
  r.quantize_into(in.plate_displacement_m, kMicrometrePerM, w.plate_displacement_um,
                  kFieldPlateDisplacement);
  for (size_t c = 0; c < w.emg_uv.size(); ++c)
    r.quantize_into(in.emg_mv[c], kMicrovoltPerMv, w.emg_uv[c], kFieldEmg0 << c);
  r.quantize_into(in.command_latency_s, kMicrosecondPerS, w.command_latency_us,
                  kFieldCommandLatency);
  w.status = in.status;
  w.last_command_seq = in.last_command_seq;
  if (r.not_finite) return {ConvertStatus::NotFinite, r.not_finite};
  if (r.saturated) w.status = static_cast<uint16_t>(w.status | kStatusValueSaturated);
  out = w;
  if (r.saturated) return {ConvertStatus::Saturated, r.saturated};
  return {};
}

SensorSample sensor_from_wire(const SensorFrame& in, const Scales& scales) noexcept {
  SensorSample s;
  s.board_time_us = in.board_time_us;
  s.knee_angle_rad = in.knee_angle_10urad / kAnglePerRad;
  s.gear_angle_rad = in.gear_angle_10urad / kAnglePerRad;
  s.motor_angle_rad = in.motor_position_counts / scales.motor_counts_per_joint_rad;
  s.motor_velocity_rad_s = in.motor_velocity_counts_s / scales.motor_counts_per_joint_rad;
  s.spring_deflection_rad = in.spring_deflection_counts / scales.spring_counts_per_rad;
  s.stiffness_motor_angle_rad = in.stiffness_motor_counts / scales.stiffness_motor_counts_per_rad;
  s.plate_displacement_m = in.plate_displacement_um / kMicrometrePerM;
  for (size_t c = 0; c < s.emg_mv.size(); ++c) s.emg_mv[c] = in.emg_uv[c] / kMicrovoltPerMv;
  s.status = in.status;
  s.last_command_seq = in.last_command_seq;
  s.command_latency_s = in.command_latency_us / kMicrosecondPerS;
  return s;
}

ConvertResult command_to_wire(const Command& in, CommandFrame& out) noexcept {
  if (in.motor_mode != kMotorModeOff && in.motor_mode != kMotorModeTorque)
    return {ConvertStatus::InvalidMode, 0};
  CommandFrame w;
  FieldResults r;
  w.answers_sensor_seq = in.answers_sensor_seq;
  w.motor_mode = in.motor_mode;
  r.quantize_into(in.torque_ref_nm, kMilliNmPerNm, w.torque_ref_mnm, kFieldTorqueRef);
  r.quantize_into(in.stiffness_setpoint_m, kMicrometrePerM, w.stiffness_setpoint_um,
                  kFieldStiffnessSetpoint);
  w.flags = in.flags;
  if (r.not_finite) return {ConvertStatus::NotFinite, r.not_finite};
  out = w;
  if (r.saturated) return {ConvertStatus::Saturated, r.saturated};
  return {};
}

Command command_from_wire(const CommandFrame& in) noexcept {
  Command c;
  c.answers_sensor_seq = in.answers_sensor_seq;
  c.motor_mode = in.motor_mode;
  c.torque_ref_nm = in.torque_ref_mnm / kMilliNmPerNm;
  c.stiffness_setpoint_m = in.stiffness_setpoint_um / kMicrometrePerM;
  c.flags = in.flags;
  return c;
}

// ---------------------------------------------------------------------------------------------
// Parser
// ---------------------------------------------------------------------------------------------
size_t Parser::feed(const uint8_t* data, size_t n) noexcept {
  if (data == nullptr || n == 0) return 0;
  if (kBufferSize - end_ < n && begin_ > 0) {  // make room: move what is buffered to the front
    std::memmove(buf_.data(), buf_.data() + begin_, buffered());
    end_ -= begin_;
    begin_ = 0;
  }
  const size_t taken = std::min(n, kBufferSize - end_);
  std::memcpy(buf_.data() + end_, data, taken);
  end_ += taken;
  stats_.bytes_received += taken;
  return taken;
}

void Parser::discard(size_t n) noexcept {
  stats_.bytes_discarded += n;
  begin_ += n;
  if (begin_ == end_) begin_ = end_ = 0;
}

// Discards everything before the first sync pair (or a last lone first sync byte).
void Parser::skip_to_sync() noexcept {
  const uint8_t* p = buf_.data() + begin_;
  const size_t n = buffered();
  size_t i = 0;
  while (i < n) {
    const void* hit = std::memchr(p + i, kSync0, n - i);
    if (hit == nullptr) {
      i = n;
      break;
    }
    i = static_cast<size_t>(static_cast<const uint8_t*>(hit) - p);
    if (i + 1 == n || p[i + 1] == kSync1) break;
    ++i;
  }
  if (i > 0) discard(i);
}

bool Parser::next(Frame& out) noexcept {
  for (;;) {
    skip_to_sync();
    const uint8_t* p = buf_.data() + begin_;
    size_t size = 0;
    switch (check_frame(p, buffered(), size)) {
      case FrameCheck::NeedMore: return false;
      case FrameCheck::Ok: break;
      // A bad candidate: search again from the byte after its first sync byte.
      case FrameCheck::NoSync: discard(1); continue;  // not reached after skip_to_sync()
      case FrameCheck::BadHeader: ++stats_.header_errors; discard(1); continue;
      case FrameCheck::BadLength: ++stats_.length_errors; discard(1); continue;
      case FrameCheck::BadCrc: ++stats_.crc_errors; discard(1); continue;
    }
    decode_frame(p, size, out);  // cannot fail: checked above
    begin_ += size;
    if (begin_ == end_) begin_ = end_ = 0;
    stats_.bytes_in_frames += size;
    ++stats_.frames_ok;
    const size_t t = type_index(out.type);
    ++stats_.frames_by_type[t];
    if (have_seq_[t] && out.seq != static_cast<uint32_t>(last_seq_[t] + 1u))
      ++stats_.sequence_gaps[t];
    have_seq_[t] = true;
    last_seq_[t] = out.seq;
    return true;
  }
}

bool Parser::drop_partial() noexcept {
  skip_to_sync();
  size_t size = 0;
  if (buffered() == 0 ||
      check_frame(buf_.data() + begin_, buffered(), size) != FrameCheck::NeedMore)
    return false;  // nothing, or something next() decides on now
  ++stats_.truncated_frames;
  discard(1);
  return true;
}

void Parser::reset() noexcept {
  discard(buffered());
  begin_ = end_ = 0;
  have_seq_ = {};
  last_seq_ = {};
}

}  // namespace exo::link
