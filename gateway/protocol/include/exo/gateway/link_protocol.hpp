// exo::link — the framed binary protocol of the serial link between the exoskeleton's low-level
// board (seed 000, Chen Sec. II-C: an STM32F103 board that reads the potentiometers, the motor
// encoders and the linear displacement sensor, and drives the motors) and the high-level
// controller (the gateway). Every byte of it is specified in gateway/PROTOCOL.md.
//
//   frame = A5 5A | version u8 | type u8 | payload length u16 | seq u32 | payload | CRC-16 u16
//   little endian; CRC-16/CCITT-FALSE over version .. end of payload.
//
// Three layers, all pure, noexcept, without allocation or exceptions:
//   * wire structs (SensorFrame, CommandFrame, BoardStatusFrame): the payload's integers as sent,
//     encode_*() writes a whole frame; the Parser decodes (or check_frame() + decode_frame());
//   * unit conversion: SensorSample / Command in SI units <-> wire structs, rounding to the wire's
//     resolution, saturating (and saying which field) and refusing non-finite values;
//   * Parser: an incremental frame parser over a fixed buffer that resynchronises after garbage,
//     CRC errors and bad headers and counts each of them.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <type_traits>
#include <utility>

namespace exo::link {

// ---------------------------------------------------------------------------------------------
// Framing
// ---------------------------------------------------------------------------------------------
inline constexpr uint8_t kSync0 = 0xA5;
inline constexpr uint8_t kSync1 = 0x5A;
inline constexpr uint8_t kProtocolVersion = 1;

inline constexpr size_t kHeaderSize = 10;  // sync 2, version 1, type 1, length 2, seq 4
inline constexpr size_t kCrcSize = 2;
inline constexpr size_t kMaxPayloadSize = 64;  // a length field above this is a framing error
inline constexpr size_t kMaxFrameSize = kHeaderSize + kMaxPayloadSize + kCrcSize;

enum class FrameType : uint8_t {
  Sensor = 1,       // board -> host, every 1 ms
  Command = 2,      // host -> board, one per sensor frame
  BoardStatus = 3,  // board -> host, every 100 ms and once after reset
};
inline constexpr size_t kFrameTypeCount = 3;
// Index of a frame type into the per-type arrays of ParserStats (0 .. kFrameTypeCount-1).
constexpr size_t type_index(FrameType type) noexcept { return static_cast<size_t>(type) - 1; }

inline constexpr size_t kSensorPayloadSize = 48;
inline constexpr size_t kCommandPayloadSize = 15;
inline constexpr size_t kBoardStatusPayloadSize = 30;
inline constexpr size_t kSensorFrameSize = kHeaderSize + kSensorPayloadSize + kCrcSize;  // 60
inline constexpr size_t kCommandFrameSize = kHeaderSize + kCommandPayloadSize + kCrcSize;  // 27
inline constexpr size_t kBoardStatusFrameSize =
    kHeaderSize + kBoardStatusPayloadSize + kCrcSize;  // 42
static_assert(kSensorPayloadSize <= kMaxPayloadSize && kCommandPayloadSize <= kMaxPayloadSize &&
              kBoardStatusPayloadSize <= kMaxPayloadSize);

// Payload length of a frame type byte in this protocol version; 0 = not a frame type.
constexpr size_t payload_size(uint8_t type) noexcept {
  switch (type) {
    case static_cast<uint8_t>(FrameType::Sensor): return kSensorPayloadSize;
    case static_cast<uint8_t>(FrameType::Command): return kCommandPayloadSize;
    case static_cast<uint8_t>(FrameType::BoardStatus): return kBoardStatusPayloadSize;
    default: return 0;
  }
}

// CRC-16/CCITT-FALSE: polynomial 0x1021, initial value 0xFFFF, no reflection, no final XOR
// ("123456789" -> 0x29B1). Pass a previous result as `crc` to continue over more bytes.
uint16_t crc16_ccitt_false(const uint8_t* data, size_t n, uint16_t crc = 0xFFFF) noexcept;

// ---------------------------------------------------------------------------------------------
// Status bits (SensorFrame::status, BoardStatusFrame::status)
// ---------------------------------------------------------------------------------------------
enum StatusBits : uint16_t {
  kStatusEStopPressed = 1u << 0,     // the emergency stop switch is pressed
  kStatusPowerCut = 1u << 1,         // the motor power rail is off (e-stop switch or battery)
  kStatusMotorTorqueOff = 1u << 2,   // the drive is disabled: torque off, backdrivable
  kStatusWatchdogTripped = 1u << 3,  // no valid command within the board's watchdog time
  kStatusOvercurrent = 1u << 4,      // a motor current limit tripped (latched)
  kStatusEncoderFault = 1u << 5,     // an encoder signal is implausible (latched)
  kStatusSensorFault = 1u << 6,      // a potentiometer / displacement sensor does not answer
  kStatusCommandRejected = 1u << 7,  // the last command had an unknown mode or torque too high
  kStatusValueSaturated = 1u << 8,   // a value of this frame was clipped to its wire range
};
inline constexpr uint16_t kStatusKnownMask = (1u << 9) - 1;  // the other bits are reserved (0)
// Bits after which the board has put the motor torque off by itself.
inline constexpr uint16_t kStatusFaultMask = kStatusEStopPressed | kStatusPowerCut |
                                             kStatusWatchdogTripped | kStatusOvercurrent |
                                             kStatusEncoderFault | kStatusSensorFault;

// ---------------------------------------------------------------------------------------------
// Command flags (CommandFrame::flags) and motor modes (the same values as idl/exo.idl)
// ---------------------------------------------------------------------------------------------
enum CommandFlags : uint16_t {
  kCommandStiffnessValid = 1u << 0,  // track stiffness_setpoint_um; else M2 holds its position
  kCommandClearFaults = 1u << 1,     // clear latched faults whose cause is gone
  kCommandSoftEStop = 1u << 2,       // software e-stop: torque off and latched until cleared
};
inline constexpr uint16_t kCommandKnownMask = (1u << 3) - 1;

inline constexpr uint8_t kMotorModeOff = 0;     // = exo::kMotorOff: torque off, backdrivable
inline constexpr uint8_t kMotorModeTorque = 1;  // = exo::kMotorTorque: track torque_ref

// ---------------------------------------------------------------------------------------------
// Wire structs: the payload fields exactly as they travel (see PROTOCOL.md for offsets)
// ---------------------------------------------------------------------------------------------
inline constexpr int kEmgChannels = 4;  // VM, VL (extensors), BF, ST (flexors), as exo::EmgFrame

struct SensorFrame {  // board -> host
  uint32_t board_time_us = 0;           // board clock at sampling (wraps after 71.6 min)
  int32_t knee_angle_10urad = 0;        // knee potentiometer, 1e-5 rad, 0 = full extension
  int32_t gear_angle_10urad = 0;        // hypocycloid external gear potentiometer, 1e-5 rad
  int32_t motor_position_counts = 0;    // motor M1 encoder, quadrature counts (wraps)
  int32_t motor_velocity_counts_s = 0;  // motor M1 encoder, counts per second
  int32_t spring_deflection_counts = 0; // spring deflection encoder, counts
  int32_t stiffness_motor_counts = 0;   // stiffness motor M2 encoder, quadrature counts
  int32_t plate_displacement_um = 0;    // linear displacement sensor (connection plate), um
  std::array<int16_t, kEmgChannels> emg_uv{};  // raw EMG, 1 uV
  uint16_t status = 0;                  // StatusBits
  uint32_t last_command_seq = 0;        // header seq of the last command applied (0 = none)
  uint16_t command_latency_us = 0;      // answered sensor frame's sampling -> that command applied
  friend bool operator==(const SensorFrame&, const SensorFrame&) = default;
};

struct CommandFrame {  // host -> board
  uint32_t answers_sensor_seq = 0;      // header seq of the sensor frame this command answers
  uint8_t motor_mode = kMotorModeOff;   // kMotorModeOff / kMotorModeTorque
  int32_t torque_ref_mnm = 0;           // joint torque reference, mNm, flexion positive
  int32_t stiffness_setpoint_um = 0;    // stiffness mechanism set point (seed 000: plate), um
  uint16_t flags = 0;                   // CommandFlags
  friend bool operator==(const CommandFrame&, const CommandFrame&) = default;
};

struct BoardStatusFrame {  // board -> host
  uint32_t uptime_ms = 0;               // since the board's reset
  uint32_t board_time_us = 0;           // the sensor frames' clock, now
  uint16_t firmware_version = 0;        // major << 8 | minor
  uint16_t watchdog_timeout_us = 0;     // no valid command for this long: torque off
  uint32_t rx_frames_ok = 0;            // the board's own parser: good frames received
  uint32_t rx_crc_errors = 0;
  uint32_t rx_framing_errors = 0;       // header and length errors
  uint32_t rx_bytes_discarded = 0;
  uint16_t status = 0;                  // StatusBits
  friend bool operator==(const BoardStatusFrame&, const BoardStatusFrame&) = default;
};

// One received frame: the header, the decoded payload of its type (the other two stay
// value-initialised) and the frame's bytes as received.
struct Frame {
  FrameType type = FrameType::Sensor;
  uint32_t seq = 0;
  SensorFrame sensor{};
  CommandFrame command{};
  BoardStatusFrame board_status{};
  std::array<uint8_t, kMaxFrameSize> wire{};
  size_t wire_size = 0;
};

// Whole frames into out[0, cap): the number of bytes written, 0 if cap is too small.
size_t encode_sensor(const SensorFrame& frame, uint32_t seq, uint8_t* out, size_t cap) noexcept;
size_t encode_command(const CommandFrame& frame, uint32_t seq, uint8_t* out, size_t cap) noexcept;
size_t encode_board_status(const BoardStatusFrame& frame, uint32_t seq, uint8_t* out,
                           size_t cap) noexcept;
// The payload of frame.type with frame.seq; 0 for an unknown type or a short buffer.
size_t encode(const Frame& frame, uint8_t* out, size_t cap) noexcept;

// What the bytes at the start of a buffer are.
enum class FrameCheck : uint8_t {
  Ok = 0,           // a whole valid frame of frame_size bytes
  NeedMore = 1,     // a valid beginning: wait for more bytes
  NoSync = 2,       // does not start with A5 5A
  BadHeader = 3,    // unknown version or frame type
  BadLength = 4,    // length above kMaxPayloadSize or not the length of the frame's type
  BadCrc = 5,
};
// Checks the bytes data[0, n) from their first byte on; frame_size is set for Ok (and for
// NeedMore once the length is known: the bytes the frame needs, else 0).
FrameCheck check_frame(const uint8_t* data, size_t n, size_t& frame_size) noexcept;
// Decodes a frame check_frame() accepted (data[0, n) holds exactly one frame) into out.
bool decode_frame(const uint8_t* data, size_t n, Frame& out) noexcept;

// ---------------------------------------------------------------------------------------------
// Physical units
// ---------------------------------------------------------------------------------------------
// Counts of the encoders per radian. The defaults are seed 000's (Chen Sec. II-B, II-C): Maxon
// HEDL 5540 encoders, 500 counts per turn read in quadrature (x4) = 2000 counts per motor turn;
// motor M1 through the GP32HP planetary gearbox (79:1) and the bevel pair (2:1), 158:1, so its
// counts are given per radian of the joint side. The spring deflection encoder is not in the
// seed: a 14-bit absolute encoder (16384 counts per turn) is assumed.
struct Scales {
  double motor_counts_per_joint_rad = 2000.0 * 158.0 / (2.0 * std::numbers::pi);
  double spring_counts_per_rad = 16384.0 / (2.0 * std::numbers::pi);
  double stiffness_motor_counts_per_rad = 2000.0 / (2.0 * std::numbers::pi);  // M2 shaft
};
// Every scale finite and positive.
bool valid(const Scales& scales) noexcept;

// Fixed wire scales (wire units per SI unit).
inline constexpr double kAnglePerRad = 1e5;        // 1e-5 rad
inline constexpr double kMicrometrePerM = 1e6;     // um
inline constexpr double kMicrovoltPerMv = 1e3;     // EMG: uV on the wire, mV in exo::EmgFrame
inline constexpr double kMilliNmPerNm = 1e3;       // mNm
inline constexpr double kMicrosecondPerS = 1e6;    // us

struct SensorSample {  // SI units; the same quantities as SensorFrame
  uint32_t board_time_us = 0;
  double knee_angle_rad = 0.0;
  double gear_angle_rad = 0.0;
  double motor_angle_rad = 0.0;          // joint side (after the gearing)
  double motor_velocity_rad_s = 0.0;     // joint side
  double spring_deflection_rad = 0.0;
  double stiffness_motor_angle_rad = 0.0;  // M2 shaft
  double plate_displacement_m = 0.0;
  std::array<double, kEmgChannels> emg_mv{};
  uint16_t status = 0;
  uint32_t last_command_seq = 0;
  double command_latency_s = 0.0;
};

struct Command {  // SI units; the same quantities as CommandFrame
  uint32_t answers_sensor_seq = 0;
  uint8_t motor_mode = kMotorModeOff;
  double torque_ref_nm = 0.0;
  double stiffness_setpoint_m = 0.0;
  uint16_t flags = 0;
};

enum class ConvertStatus : uint8_t {
  Ok = 0,
  Saturated = 1,     // written, with the fields in ConvertResult::fields clipped to their range
  NotFinite = 2,     // refused (nothing written): the fields in ConvertResult::fields are NaN/inf
  InvalidMode = 3,   // refused: motor_mode is neither off nor torque
  InvalidScale = 4,  // refused: a scale is not finite and positive
};

// Bit of each field in ConvertResult::fields.
enum SensorField : uint32_t {
  kFieldKneeAngle = 1u << 0,
  kFieldGearAngle = 1u << 1,
  kFieldMotorAngle = 1u << 2,
  kFieldMotorVelocity = 1u << 3,
  kFieldSpringDeflection = 1u << 4,
  kFieldStiffnessMotorAngle = 1u << 5,
  kFieldPlateDisplacement = 1u << 6,
  kFieldEmg0 = 1u << 7,  // channel c: kFieldEmg0 << c
  kFieldCommandLatency = 1u << 11,
};
enum CommandField : uint32_t {
  kFieldTorqueRef = 1u << 0,
  kFieldStiffnessSetpoint = 1u << 1,
};

struct ConvertResult {
  ConvertStatus status = ConvertStatus::Ok;
  uint32_t fields = 0;  // SensorField / CommandField bits that were saturated or not finite
  bool ok() const noexcept { return status == ConvertStatus::Ok; }
  bool written() const noexcept {
    return status == ConvertStatus::Ok || status == ConvertStatus::Saturated;
  }
};

// Rounds si * wire_per_si to the nearest wire unit (halves away from zero) and clips it to the
// range of T; Saturated if clipped, NotFinite (out untouched) for a NaN or infinite si.
template <class T>
ConvertStatus quantize(double si, double wire_per_si, T& out) noexcept {
  static_assert(std::is_integral_v<T> && sizeof(T) <= 4);
  if (!std::isfinite(si)) return ConvertStatus::NotFinite;
  const double wire = std::round(si * wire_per_si);  // +-inf for a huge product: clipped below
  if (std::isnan(wire)) return ConvertStatus::NotFinite;  // a NaN scale
  constexpr double kLo = static_cast<double>(std::numeric_limits<T>::min());
  constexpr double kHi = static_cast<double>(std::numeric_limits<T>::max());
  if (wire < kLo) {
    out = std::numeric_limits<T>::min();
    return ConvertStatus::Saturated;
  }
  if (wire > kHi) {
    out = std::numeric_limits<T>::max();
    return ConvertStatus::Saturated;
  }
  out = static_cast<T>(wire);
  return ConvertStatus::Ok;
}

// SI -> wire. A saturated sample is written with kStatusValueSaturated set in its status; a
// sample with a non-finite value is refused (out untouched). The latency saturates at 65.535 ms
// (and a negative one at 0).
ConvertResult sensor_to_wire(const SensorSample& in, const Scales& scales,
                             SensorFrame& out) noexcept;
SensorSample sensor_from_wire(const SensorFrame& in, const Scales& scales) noexcept;
ConvertResult command_to_wire(const Command& in, CommandFrame& out) noexcept;
Command command_from_wire(const CommandFrame& in) noexcept;

// ---------------------------------------------------------------------------------------------
// Parser
// ---------------------------------------------------------------------------------------------
// Every byte received ends up in exactly one of: a good frame (bytes_in_frames), the discarded
// bytes, or the parser's buffer: bytes_received == bytes_in_frames + bytes_discarded + buffered().
struct ParserStats {
  uint64_t bytes_received = 0;
  uint64_t bytes_in_frames = 0;    // bytes of the good frames
  uint64_t bytes_discarded = 0;    // everything else: garbage, bad frames, dropped partial frames
  uint64_t frames_ok = 0;
  uint64_t crc_errors = 0;         // a complete candidate frame whose CRC does not match
  uint64_t length_errors = 0;      // length field above kMaxPayloadSize or not the type's length
  uint64_t header_errors = 0;      // unknown version or frame type after a sync pair
  uint64_t truncated_frames = 0;   // partial frames given up by drop_partial()
  std::array<uint64_t, kFrameTypeCount> frames_by_type{};
  // Frames whose seq is not the previous good frame's of the same type + 1 (mod 2^32).
  std::array<uint64_t, kFrameTypeCount> sequence_gaps{};
  uint64_t errors() const noexcept { return crc_errors + length_errors + header_errors; }
};

// Incremental parser: feed() bytes as they arrive, then next() until it returns false. After a
// bad candidate (bad header, bad length, bad CRC) the search for the next sync pair restarts at
// the byte after the candidate's first sync byte, so a frame that began inside the bad one's
// claimed length is still found. A partial frame is waited for; drop_partial() gives it up (call
// it when the link has been idle for longer than a frame takes).
class Parser {
 public:
  static constexpr size_t kBufferSize = 256;  // >= kMaxFrameSize: a full buffer always progresses
  static_assert(kBufferSize >= kMaxFrameSize);

  // Copies as many bytes as fit; returns how many. Fewer than n only when the buffer is full:
  // call next() (which then always consumes bytes) and feed the rest.
  size_t feed(const uint8_t* data, size_t n) noexcept;
  // The next good frame, if the buffer holds one; false = need more bytes.
  bool next(Frame& out) noexcept;
  // feed() + next() over all of data[0, n): on_frame(const Frame&) for every good frame.
  template <class OnFrame>
  void consume(const uint8_t* data, size_t n, Frame& scratch, OnFrame&& on_frame) noexcept(
      noexcept(on_frame(std::as_const(scratch))));
  // Gives up the partial frame at the start of the buffer (its first byte is discarded, the rest
  // searched again by next()); true if there was one. Counted as a truncated frame.
  bool drop_partial() noexcept;
  // Forgets the buffered bytes (counted as discarded) and the sequence history.
  void reset() noexcept;

  size_t buffered() const noexcept { return end_ - begin_; }
  const ParserStats& stats() const noexcept { return stats_; }

 private:
  void discard(size_t n) noexcept;
  void skip_to_sync() noexcept;

  std::array<uint8_t, kBufferSize> buf_{};
  size_t begin_ = 0;
  size_t end_ = 0;
  std::array<bool, kFrameTypeCount> have_seq_{};
  std::array<uint32_t, kFrameTypeCount> last_seq_{};
  ParserStats stats_{};
};

template <class OnFrame>
void Parser::consume(const uint8_t* data, size_t n, Frame& scratch, OnFrame&& on_frame) noexcept(
    noexcept(on_frame(std::as_const(scratch)))) {
  for (;;) {
    const size_t taken = feed(data, n);
    data += taken;
    n -= taken;
    while (next(scratch)) on_frame(std::as_const(scratch));
    if (n == 0) return;
  }
}

}  // namespace exo::link
