// Physical units (PROTOCOL.md, "Units and scales"): SI -> wire rounding, saturation with the field
// named and the frame flagged, refusal of NaN / infinity / an unknown mode / a bad scale, and
// randomized round trips both ways.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>

#include "exo/gateway/link_protocol.hpp"

namespace exo::link {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

SensorSample typical_sample() {
  SensorSample s;
  s.board_time_us = 123'456;
  s.knee_angle_rad = 1.0;
  s.gear_angle_rad = -0.25;
  s.motor_angle_rad = 0.9;
  s.motor_velocity_rad_s = -2.5;
  s.spring_deflection_rad = 0.05;
  s.stiffness_motor_angle_rad = 12.0;
  s.plate_displacement_m = 0.0123;
  s.emg_mv = {0.5, -1.25, 2.0, -0.001};
  s.status = kStatusWatchdogTripped;
  s.last_command_seq = 77;
  s.command_latency_s = 250e-6;
  return s;
}

TEST(LinkUnits, QuantizeRoundsToNearestHalvesAwayFromZero) {
  int32_t v = 0;
  EXPECT_EQ(quantize(1.000004, kAnglePerRad, v), ConvertStatus::Ok);
  EXPECT_EQ(v, 100'000);
  EXPECT_EQ(quantize(1.000006, kAnglePerRad, v), ConvertStatus::Ok);
  EXPECT_EQ(v, 100'001);
  EXPECT_EQ(quantize(2.5, 1.0, v), ConvertStatus::Ok);
  EXPECT_EQ(v, 3);
  EXPECT_EQ(quantize(-2.5, 1.0, v), ConvertStatus::Ok);
  EXPECT_EQ(v, -3);
}

TEST(LinkUnits, QuantizeSaturatesAtTheTypeRange) {
  int16_t e = 0;
  EXPECT_EQ(quantize(32.767, kMicrovoltPerMv, e), ConvertStatus::Ok);
  EXPECT_EQ(e, 32767);
  EXPECT_EQ(quantize(32.768, kMicrovoltPerMv, e), ConvertStatus::Saturated);
  EXPECT_EQ(e, 32767);
  EXPECT_EQ(quantize(-32.768, kMicrovoltPerMv, e), ConvertStatus::Ok);
  EXPECT_EQ(e, -32768);
  EXPECT_EQ(quantize(-1e300, kMicrovoltPerMv, e), ConvertStatus::Saturated);
  EXPECT_EQ(e, -32768);
  int32_t v = 0;
  EXPECT_EQ(quantize(1e300, 1e300, v), ConvertStatus::Saturated);  // product is +inf
  EXPECT_EQ(v, std::numeric_limits<int32_t>::max());
  uint16_t u = 7;
  EXPECT_EQ(quantize(-1e-6, kMicrosecondPerS, u), ConvertStatus::Saturated);  // negative -> 0
  EXPECT_EQ(u, 0);
  EXPECT_EQ(quantize(0.1, kMicrosecondPerS, u), ConvertStatus::Saturated);
  EXPECT_EQ(u, 65535);
}

TEST(LinkUnits, QuantizeRefusesNonFinite) {
  int32_t v = 42;
  EXPECT_EQ(quantize(kNan, 1.0, v), ConvertStatus::NotFinite);
  EXPECT_EQ(quantize(kInf, 1.0, v), ConvertStatus::NotFinite);
  EXPECT_EQ(quantize(-kInf, 1.0, v), ConvertStatus::NotFinite);
  EXPECT_EQ(quantize(1.0, kNan, v), ConvertStatus::NotFinite);
  EXPECT_EQ(v, 42);  // untouched
}

TEST(LinkUnits, SensorToWireUsesTheDocumentedScales) {
  const Scales scales;
  SensorFrame w;
  const ConvertResult r = sensor_to_wire(typical_sample(), scales, w);
  ASSERT_EQ(r.status, ConvertStatus::Ok);
  EXPECT_EQ(r.fields, 0u);
  EXPECT_EQ(w.board_time_us, 123'456u);
  EXPECT_EQ(w.knee_angle_10urad, 100'000);
  EXPECT_EQ(w.gear_angle_10urad, -25'000);
  // Seed 000: 2000 counts per motor turn, 158:1 -> 316000 counts per joint turn.
  EXPECT_NEAR(scales.motor_counts_per_joint_rad * 2.0 * std::numbers::pi, 316'000.0, 1e-6);
  constexpr double kTurn = 2.0 * std::numbers::pi;
  EXPECT_EQ(w.motor_position_counts, 45'264);      // 0.9 rad * 316000 / 2 pi = 45263.67
  EXPECT_EQ(w.motor_velocity_counts_s, -125'732);  // -2.5 rad/s -> -125732.4
  EXPECT_EQ(w.spring_deflection_counts, 130);      // 0.05 rad * 16384 / 2 pi = 130.38
  EXPECT_EQ(w.stiffness_motor_counts, 3'820);      // 12 rad * 2000 / 2 pi = 3819.7
  EXPECT_NEAR(w.motor_position_counts, 0.9 * 316'000.0 / kTurn, 0.5);
  EXPECT_EQ(w.plate_displacement_um, 12'300);
  EXPECT_EQ(w.emg_uv[0], 500);
  EXPECT_EQ(w.emg_uv[1], -1250);
  EXPECT_EQ(w.emg_uv[2], 2000);
  EXPECT_EQ(w.emg_uv[3], -1);
  EXPECT_EQ(w.status, kStatusWatchdogTripped);  // not flagged saturated
  EXPECT_EQ(w.last_command_seq, 77u);
  EXPECT_EQ(w.command_latency_us, 250);
}

TEST(LinkUnits, SensorSaturationNamesTheFieldsAndFlagsTheFrame) {
  SensorSample s = typical_sample();
  s.emg_mv[2] = 40.0;            // above 32.767 mV
  s.knee_angle_rad = -1e6;       // below -21474.83648 rad
  s.command_latency_s = 1.0;     // above 65.535 ms
  SensorFrame w;
  const ConvertResult r = sensor_to_wire(s, Scales{}, w);
  EXPECT_EQ(r.status, ConvertStatus::Saturated);
  EXPECT_TRUE(r.written());
  EXPECT_EQ(r.fields, (kFieldEmg0 << 2) | kFieldKneeAngle | kFieldCommandLatency);
  EXPECT_EQ(w.emg_uv[2], 32767);
  EXPECT_EQ(w.knee_angle_10urad, std::numeric_limits<int32_t>::min());
  EXPECT_EQ(w.command_latency_us, 65535);
  EXPECT_EQ(w.status, kStatusWatchdogTripped | kStatusValueSaturated);
  EXPECT_EQ(w.emg_uv[0], 500);  // the others as usual
}

TEST(LinkUnits, SensorWithNaNIsRefusedAndNothingWritten) {
  for (int field = 0; field < 12; ++field) {
    SensorSample s = typical_sample();
    double* values[] = {&s.knee_angle_rad, &s.gear_angle_rad, &s.motor_angle_rad,
                        &s.motor_velocity_rad_s, &s.spring_deflection_rad,
                        &s.stiffness_motor_angle_rad, &s.plate_displacement_m, &s.emg_mv[0],
                        &s.emg_mv[1], &s.emg_mv[2], &s.emg_mv[3], &s.command_latency_s};
    *values[field] = field % 2 ? kNan : -kInf;
    SensorFrame w;
    w.board_time_us = 99;
    const ConvertResult r = sensor_to_wire(s, Scales{}, w);
    EXPECT_EQ(r.status, ConvertStatus::NotFinite) << field;
    EXPECT_FALSE(r.written());
    EXPECT_EQ(r.fields, 1u << field) << field;  // the fields' bits are in this order
    EXPECT_EQ(w.board_time_us, 99u);  // untouched
    EXPECT_EQ(w.knee_angle_10urad, 0);
  }
}

TEST(LinkUnits, NaNWinsOverSaturation) {
  SensorSample s = typical_sample();
  s.emg_mv[0] = 1e9;
  s.plate_displacement_m = kNan;
  SensorFrame w;
  const ConvertResult r = sensor_to_wire(s, Scales{}, w);
  EXPECT_EQ(r.status, ConvertStatus::NotFinite);
  EXPECT_EQ(r.fields, static_cast<uint32_t>(kFieldPlateDisplacement));
}

TEST(LinkUnits, BadScalesAreRefused) {
  for (const double bad : {0.0, -1.0, kNan, kInf}) {
    Scales scales;
    scales.spring_counts_per_rad = bad;
    EXPECT_FALSE(valid(scales));
    SensorFrame w;
    EXPECT_EQ(sensor_to_wire(typical_sample(), scales, w).status, ConvertStatus::InvalidScale);
  }
  EXPECT_TRUE(valid(Scales{}));
}

TEST(LinkUnits, CommandToWire) {
  Command c{1000, kMotorModeTorque, -12.5, 0.015, kCommandStiffnessValid};
  CommandFrame w;
  ConvertResult r = command_to_wire(c, w);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(w, (CommandFrame{1000, kMotorModeTorque, -12'500, 15'000, kCommandStiffnessValid}));
  const Command back = command_from_wire(w);
  EXPECT_EQ(back.torque_ref_nm, -12.5);
  EXPECT_DOUBLE_EQ(back.stiffness_setpoint_m, 0.015);
  EXPECT_EQ(back.answers_sensor_seq, 1000u);
  EXPECT_EQ(back.flags, kCommandStiffnessValid);

  c.torque_ref_nm = 3e6;  // above 2147483.647 Nm
  r = command_to_wire(c, w);
  EXPECT_EQ(r.status, ConvertStatus::Saturated);
  EXPECT_EQ(r.fields, static_cast<uint32_t>(kFieldTorqueRef));
  EXPECT_EQ(w.torque_ref_mnm, std::numeric_limits<int32_t>::max());
}

TEST(LinkUnits, CommandRefusals) {
  const CommandFrame before{5, kMotorModeOff, 1, 2, 3};
  CommandFrame w = before;
  Command c{1, kMotorModeTorque, kNan, 0.0, 0};
  ConvertResult r = command_to_wire(c, w);
  EXPECT_EQ(r.status, ConvertStatus::NotFinite);
  EXPECT_EQ(r.fields, static_cast<uint32_t>(kFieldTorqueRef));
  c = {1, kMotorModeTorque, 1.0, kInf, 0};
  r = command_to_wire(c, w);
  EXPECT_EQ(r.status, ConvertStatus::NotFinite);
  EXPECT_EQ(r.fields, static_cast<uint32_t>(kFieldStiffnessSetpoint));
  c = {1, 2, 1.0, 0.0, 0};
  EXPECT_EQ(command_to_wire(c, w).status, ConvertStatus::InvalidMode);
  EXPECT_EQ(w, before);  // untouched by every refusal
}

TEST(LinkUnits, RandomizedSiRoundTripWithinHalfAResolutionStep) {
  std::mt19937_64 rng(2026);
  std::uniform_real_distribution<double> angle(-10.0, 10.0), vel(-8.0, 8.0), emg(-30.0, 30.0),
      plate(-0.05, 0.05), lat(0.0, 0.06);
  const Scales scales;
  for (int i = 0; i < 20'000; ++i) {
    SensorSample s;
    s.knee_angle_rad = angle(rng);
    s.gear_angle_rad = angle(rng);
    s.motor_angle_rad = angle(rng);
    s.motor_velocity_rad_s = vel(rng);
    s.spring_deflection_rad = angle(rng) / 50.0;
    s.stiffness_motor_angle_rad = angle(rng) * 100.0;
    s.plate_displacement_m = plate(rng);
    for (double& e : s.emg_mv) e = emg(rng);
    s.command_latency_s = lat(rng);
    SensorFrame w;
    ASSERT_TRUE(sensor_to_wire(s, scales, w).ok());
    const SensorSample b = sensor_from_wire(w, scales);
    ASSERT_NEAR(b.knee_angle_rad, s.knee_angle_rad, 0.5e-5 + 1e-12);
    ASSERT_NEAR(b.gear_angle_rad, s.gear_angle_rad, 0.5e-5 + 1e-12);
    ASSERT_NEAR(b.motor_angle_rad, s.motor_angle_rad,
                0.5 / scales.motor_counts_per_joint_rad + 1e-12);
    ASSERT_NEAR(b.motor_velocity_rad_s, s.motor_velocity_rad_s,
                0.5 / scales.motor_counts_per_joint_rad + 1e-12);
    ASSERT_NEAR(b.spring_deflection_rad, s.spring_deflection_rad,
                0.5 / scales.spring_counts_per_rad + 1e-12);
    ASSERT_NEAR(b.stiffness_motor_angle_rad, s.stiffness_motor_angle_rad,
                0.5 / scales.stiffness_motor_counts_per_rad + 1e-12);
    ASSERT_NEAR(b.plate_displacement_m, s.plate_displacement_m, 0.5e-6 + 1e-15);
    for (size_t c = 0; c < s.emg_mv.size(); ++c)
      ASSERT_NEAR(b.emg_mv[c], s.emg_mv[c], 0.5e-3 + 1e-12);
    ASSERT_NEAR(b.command_latency_s, s.command_latency_s, 0.5e-6 + 1e-15);
  }
}

TEST(LinkUnits, RandomizedWireRoundTripIsExact) {
  std::mt19937_64 rng(99);
  std::uniform_int_distribution<int32_t> i32(std::numeric_limits<int32_t>::min(),
                                             std::numeric_limits<int32_t>::max());
  std::uniform_int_distribution<int> i16(-32768, 32767), u16(0, 65535);
  const Scales scales;
  for (int i = 0; i < 20'000; ++i) {
    SensorFrame w{static_cast<uint32_t>(i32(rng)), i32(rng), i32(rng), i32(rng), i32(rng),
                  i32(rng), i32(rng), i32(rng),
                  {static_cast<int16_t>(i16(rng)), static_cast<int16_t>(i16(rng)),
                   static_cast<int16_t>(i16(rng)), static_cast<int16_t>(i16(rng))},
                  static_cast<uint16_t>(u16(rng) & ~kStatusValueSaturated),
                  static_cast<uint32_t>(i32(rng)), static_cast<uint16_t>(u16(rng))};
    SensorFrame back;
    ASSERT_TRUE(sensor_to_wire(sensor_from_wire(w, scales), scales, back).ok());
    ASSERT_EQ(back, w);
    const CommandFrame c{static_cast<uint32_t>(i32(rng)), static_cast<uint8_t>(i % 2), i32(rng),
                         i32(rng), static_cast<uint16_t>(u16(rng))};
    CommandFrame cback;
    ASSERT_TRUE(command_to_wire(command_from_wire(c), cback).ok());
    ASSERT_EQ(cback, c);
  }
}

}  // namespace
}  // namespace exo::link
