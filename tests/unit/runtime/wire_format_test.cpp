// Both vendors put the same bytes on the wire.
//
// For several message types, the same values are encoded
//  - the Cyclone way: Cyclone's CDR stream writer driven by the idlc descriptor (what Cyclone does
//    internally and what the runtime's generic Fast DDS type does), and through Cyclone's own
//    serdata (the bytes a Cyclone writer really sends, taken back with dds_takecdr);
//  - through fastddsgen's generated class and PubSubType;
// and compared byte for byte. Each side also decodes the other's bytes. Then samples travel over
// real DDS on loopback inside this process, in every vendor direction: runtime Fast DDS writer ->
// runtime Cyclone reader (domain 201), runtime Cyclone writer -> runtime Fast DDS reader
// (domain 202), fastddsgen-typed Fast DDS writer -> runtime Fast DDS reader (the runtime's generic
// type decoding fastddsgen bytes) and runtime Fast DDS writer -> fastddsgen-typed reader; every
// sample must arrive equal field by field. Last, the runtime's Fast DDS writers send the key hash
// Cyclone computes for the keyed ServiceStatus. Each test runs in its own process under ctest;
// run directly, the whole binary stays under the 40 Fast DDS participants per process that the
// default DiscoveryConfig's initial peers cover.
//
// Fast DDS headers come first: Cyclone's ddsi headers define PID_* macros that break them.
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/rtps/common/SerializedPayload.h>
#include <fastrtps/utils/IPLocator.h>

#include "fastdds/exo.h"
#include "fastdds/exoPubSubTypes.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <unistd.h>

#include <array>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

#include <dds/dds.h>
#include <dds/ddsi/ddsi_cdrstream.h>
#include <dds/ddsi/ddsi_serdata.h>

#include "exo/runtime/dds.hpp"
#include "exo/runtime/messages.hpp"

namespace {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::rtps::SerializedPayload_t;
using exo::rt::set_string;
using Bytes = std::vector<uint8_t>;
using namespace std::chrono_literals;

constexpr uint32_t kDomainFastToCyclone = 201;
constexpr uint32_t kDomainCycloneToFast = 202;
constexpr int kSamples = 20;
constexpr uint64_t kSeqBase = 0x0102030405060000ULL;  // distinctive bytes, index in the low bits

// A string of exactly `len` characters, different for each (i, salt).
std::string text(int i, char salt, size_t len) {
  std::string s;
  for (size_t k = 0; k < len; ++k)
    s += static_cast<char>('a' + static_cast<int>((static_cast<size_t>(i) * 7 + k + static_cast<size_t>(salt)) % 26));
  return s;
}
// Distinct per field and per sample, with fractional bits that a float/double mix-up would lose.
double dv(int i, int field) { return (field % 2 ? -1.0 : 1.0) * (field * 1000.0 + i + 1.0 / 3.0); }
template <class T>
T iv(int i, int field) {
  return static_cast<T>(field * 0x01010101u + static_cast<unsigned>(i) * 3u + 1u);
}

// ---- the message types: the C struct, the fastddsgen class, and conversions ----
// make(i) fills the struct with `fill` first (padding, bytes past string terminators), then sets
// every field; sample 0 holds the edge cases: strings at their bound, empty strings.

struct JointStateCase {
  using C = exo_JointState;
  using Fast = exo::JointState;
  using FastType = exo::JointStatePubSubType;
  static const dds_topic_descriptor_t& desc() { return exo_JointState_desc; }
  static C make(int i, unsigned char fill = 0xA5) {
    C c;
    std::memset(&c, fill, sizeof c);
    c.source_seq = kSeqBase + static_cast<uint64_t>(i);
    c.source_stamp_ns = -1'234'567'890'123LL - i;
    c.knee_angle_rad = dv(i, 1);
    c.knee_velocity_rad_s = dv(i, 2);
    c.motor_angle_rad = dv(i, 3);
    c.motor_velocity_rad_s = dv(i, 4);
    c.spring_deflection_rad = dv(i, 5);
    c.spring_torque_nm = dv(i, 6);
    c.actuator_stiffness_nm_per_rad = dv(i, 12);
    c.mechanism_position = dv(i, 13);
    c.desired_knee_angle_rad = dv(i, 7);
    c.gait_phase = dv(i, 8);
    c.true_human_torque_nm = dv(i, 16);
    c.torque_sensor_nm = dv(i, 14);
    c.marker = iv<uint32_t>(i, 15);
    c.flags = iv<uint32_t>(i, 9);
    c.applied_command_seq = 0xFEDCBA9876543210ULL - static_cast<uint64_t>(i);
    c.applied_command_latency_ns = 987'654'321LL + i;
    return c;
  }
  static Fast to_fast(const C& c) {
    Fast f;
    f.source_seq(c.source_seq);
    f.source_stamp_ns(c.source_stamp_ns);
    f.knee_angle_rad(c.knee_angle_rad);
    f.knee_velocity_rad_s(c.knee_velocity_rad_s);
    f.motor_angle_rad(c.motor_angle_rad);
    f.motor_velocity_rad_s(c.motor_velocity_rad_s);
    f.spring_deflection_rad(c.spring_deflection_rad);
    f.spring_torque_nm(c.spring_torque_nm);
    f.actuator_stiffness_nm_per_rad(c.actuator_stiffness_nm_per_rad);
    f.mechanism_position(c.mechanism_position);
    f.desired_knee_angle_rad(c.desired_knee_angle_rad);
    f.gait_phase(c.gait_phase);
    f.true_human_torque_nm(c.true_human_torque_nm);
    f.torque_sensor_nm(c.torque_sensor_nm);
    f.marker(c.marker);
    f.flags(c.flags);
    f.applied_command_seq(c.applied_command_seq);
    f.applied_command_latency_ns(c.applied_command_latency_ns);
    return f;
  }
  static C from_fast(const Fast& f) {
    C c{};
    c.source_seq = f.source_seq();
    c.source_stamp_ns = f.source_stamp_ns();
    c.knee_angle_rad = f.knee_angle_rad();
    c.knee_velocity_rad_s = f.knee_velocity_rad_s();
    c.motor_angle_rad = f.motor_angle_rad();
    c.motor_velocity_rad_s = f.motor_velocity_rad_s();
    c.spring_deflection_rad = f.spring_deflection_rad();
    c.spring_torque_nm = f.spring_torque_nm();
    c.actuator_stiffness_nm_per_rad = f.actuator_stiffness_nm_per_rad();
    c.mechanism_position = f.mechanism_position();
    c.desired_knee_angle_rad = f.desired_knee_angle_rad();
    c.gait_phase = f.gait_phase();
    c.true_human_torque_nm = f.true_human_torque_nm();
    c.torque_sensor_nm = f.torque_sensor_nm();
    c.marker = f.marker();
    c.flags = f.flags();
    c.applied_command_seq = f.applied_command_seq();
    c.applied_command_latency_ns = f.applied_command_latency_ns();
    return c;
  }
  static void expect_same(const C& a, const C& b) {
    EXPECT_EQ(a.source_seq, b.source_seq);
    EXPECT_EQ(a.source_stamp_ns, b.source_stamp_ns);
    EXPECT_EQ(a.knee_angle_rad, b.knee_angle_rad);
    EXPECT_EQ(a.knee_velocity_rad_s, b.knee_velocity_rad_s);
    EXPECT_EQ(a.motor_angle_rad, b.motor_angle_rad);
    EXPECT_EQ(a.motor_velocity_rad_s, b.motor_velocity_rad_s);
    EXPECT_EQ(a.spring_deflection_rad, b.spring_deflection_rad);
    EXPECT_EQ(a.spring_torque_nm, b.spring_torque_nm);
    EXPECT_EQ(a.actuator_stiffness_nm_per_rad, b.actuator_stiffness_nm_per_rad);
    EXPECT_EQ(a.mechanism_position, b.mechanism_position);
    EXPECT_EQ(a.desired_knee_angle_rad, b.desired_knee_angle_rad);
    EXPECT_EQ(a.gait_phase, b.gait_phase);
    EXPECT_EQ(a.true_human_torque_nm, b.true_human_torque_nm);
    EXPECT_EQ(a.torque_sensor_nm, b.torque_sensor_nm);
    EXPECT_EQ(a.marker, b.marker);
    EXPECT_EQ(a.flags, b.flags);
    EXPECT_EQ(a.applied_command_seq, b.applied_command_seq);
    EXPECT_EQ(a.applied_command_latency_ns, b.applied_command_latency_ns);
  }
  static uint64_t index_of(const C& c) { return c.source_seq - kSeqBase; }
};

struct EmgFrameCase {
  using C = exo_EmgFrame;
  using Fast = exo::EmgFrame;
  using FastType = exo::EmgFramePubSubType;
  static const dds_topic_descriptor_t& desc() { return exo_EmgFrame_desc; }
  static C make(int i, unsigned char fill = 0xA5) {
    C c;
    std::memset(&c, fill, sizeof c);
    c.source_seq = kSeqBase + static_cast<uint64_t>(i);
    c.source_stamp_ns = 5'000'000'000LL + i;
    for (int k = 0; k < 8; ++k) c.raw_mv[k] = static_cast<float>(dv(i, k)) / 1024.0f;
    c.channel_count = static_cast<uint8_t>(4 + i);
    return c;
  }
  static Fast to_fast(const C& c) {
    Fast f;
    f.source_seq(c.source_seq);
    f.source_stamp_ns(c.source_stamp_ns);
    std::array<float, 8> raw{};
    std::copy(std::begin(c.raw_mv), std::end(c.raw_mv), raw.begin());
    f.raw_mv(raw);
    f.channel_count(c.channel_count);
    return f;
  }
  static C from_fast(const Fast& f) {
    C c{};
    c.source_seq = f.source_seq();
    c.source_stamp_ns = f.source_stamp_ns();
    for (size_t k = 0; k < 8; ++k) c.raw_mv[k] = f.raw_mv()[k];
    c.channel_count = f.channel_count();
    return c;
  }
  static void expect_same(const C& a, const C& b) {
    EXPECT_EQ(a.source_seq, b.source_seq);
    EXPECT_EQ(a.source_stamp_ns, b.source_stamp_ns);
    for (int k = 0; k < 8; ++k) EXPECT_EQ(a.raw_mv[k], b.raw_mv[k]) << "raw_mv[" << k << "]";
    EXPECT_EQ(a.channel_count, b.channel_count);
  }
  static uint64_t index_of(const C& c) { return c.source_seq - kSeqBase; }
};

struct HumanEstimateCase {
  using C = exo_HumanEstimate;
  using Fast = exo::HumanEstimate;
  using FastType = exo::HumanEstimatePubSubType;
  static const dds_topic_descriptor_t& desc() { return exo_HumanEstimate_desc; }
  static C make(int i, unsigned char fill = 0xA5) {
    C c;
    std::memset(&c, fill, sizeof c);
    c.source_seq = kSeqBase + static_cast<uint64_t>(i);
    c.source_stamp_ns = 77'000'000'000LL + i;
    c.torque_nm = dv(i, 1);
    c.stiffness_index = dv(i, 2);
    c.stiffness_nm_per_rad = dv(i, 3);
    for (int k = 0; k < 6; ++k) c.activation[k] = dv(i, 10 + k) / 65536.0;
    for (int k = 0; k < 6; ++k) c.muscle_force_n[k] = dv(i, 20 + k);
    c.muscle_count = static_cast<uint8_t>(4 + i % 3);
    c.validity = iv<uint32_t>(i, 5);
    set_string(c.model, i == 0 ? text(i, 'm', 23) : "gain-" + std::to_string(i));  // 23 = bound
    return c;
  }
  static Fast to_fast(const C& c) {
    Fast f;
    f.source_seq(c.source_seq);
    f.source_stamp_ns(c.source_stamp_ns);
    f.torque_nm(c.torque_nm);
    f.stiffness_index(c.stiffness_index);
    f.stiffness_nm_per_rad(c.stiffness_nm_per_rad);
    std::array<double, 6> a{}, force{};
    std::copy(std::begin(c.activation), std::end(c.activation), a.begin());
    std::copy(std::begin(c.muscle_force_n), std::end(c.muscle_force_n), force.begin());
    f.activation(a);
    f.muscle_force_n(force);
    f.muscle_count(c.muscle_count);
    f.validity(c.validity);
    f.model(eprosima::fastrtps::fixed_string<23>(c.model));
    return f;
  }
  static C from_fast(const Fast& f) {
    C c{};
    c.source_seq = f.source_seq();
    c.source_stamp_ns = f.source_stamp_ns();
    c.torque_nm = f.torque_nm();
    c.stiffness_index = f.stiffness_index();
    c.stiffness_nm_per_rad = f.stiffness_nm_per_rad();
    for (size_t k = 0; k < 6; ++k) c.activation[k] = f.activation()[k];
    for (size_t k = 0; k < 6; ++k) c.muscle_force_n[k] = f.muscle_force_n()[k];
    c.muscle_count = f.muscle_count();
    c.validity = f.validity();
    set_string(c.model, f.model().c_str());
    return c;
  }
  static void expect_same(const C& a, const C& b) {
    EXPECT_EQ(a.source_seq, b.source_seq);
    EXPECT_EQ(a.source_stamp_ns, b.source_stamp_ns);
    EXPECT_EQ(a.torque_nm, b.torque_nm);
    EXPECT_EQ(a.stiffness_index, b.stiffness_index);
    EXPECT_EQ(a.stiffness_nm_per_rad, b.stiffness_nm_per_rad);
    for (int k = 0; k < 6; ++k) EXPECT_EQ(a.activation[k], b.activation[k]) << "activation[" << k << "]";
    for (int k = 0; k < 6; ++k) EXPECT_EQ(a.muscle_force_n[k], b.muscle_force_n[k]) << "muscle_force_n[" << k << "]";
    EXPECT_EQ(a.muscle_count, b.muscle_count);
    EXPECT_EQ(a.validity, b.validity);
    EXPECT_STREQ(a.model, b.model);
  }
  static uint64_t index_of(const C& c) { return c.source_seq - kSeqBase; }
};

struct ServiceStatusCase {
  using C = exo_ServiceStatus;
  using Fast = exo::ServiceStatus;
  using FastType = exo::ServiceStatusPubSubType;
  static const dds_topic_descriptor_t& desc() { return exo_ServiceStatus_desc; }
  static C make(int i, unsigned char fill = 0xA5) {
    C c;
    std::memset(&c, fill, sizeof c);
    // Instances keyed by device and name; sample 0's name is at the bound, sample 1 is a lone
    // device's (""), sample 2 has a short device (a key under 16 bytes, sent unhashed).
    set_string(c.device, i == 1 ? std::string() : i == 2 ? "k" : "knee-" + std::to_string(i % 2));
    set_string(c.name, i == 0 ? text(i, 'n', 31) : "svc-" + std::to_string(i % 3));
    set_string(c.host, i == 0 ? std::string() : "host-" + std::to_string(i));
    set_string(c.vendor, i % 2 ? "fastdds" : "cyclone");
    c.pid = -100 - i;
    c.lifecycle = static_cast<uint8_t>(i % 5);
    c.stamp_ns = 1'700'000'000'000'000'000LL + i;
    c.uptime_s = dv(i, 1);
    c.cycles = kSeqBase + static_cast<uint64_t>(i);
    c.rate_hz = dv(i, 2);
    c.lateness_p50_us = dv(i, 3);
    c.lateness_p99_us = dv(i, 4);
    c.lateness_max_us = dv(i, 5);
    c.compute_p50_us = dv(i, 6);
    c.compute_max_us = dv(i, 7);
    c.deadline_misses = 0x1111111111111111ULL * static_cast<uint64_t>(i % 15);
    c.sequence_gaps = iv<uint64_t>(i, 8);
    c.cpu_percent = dv(i, 9);
    set_string(c.detail, i == 0 ? text(i, 'd', 95) : "detail " + text(i, 'x', static_cast<size_t>(i)));
    set_string(c.inputs, i == 0 ? text(i, 'i', 127) : i == 1 ? std::string() : "emg/raw,exo/joint_state");
    return c;
  }
  static Fast to_fast(const C& c) {
    Fast f;
    f.device(eprosima::fastrtps::fixed_string<31>(c.device));
    f.name(eprosima::fastrtps::fixed_string<31>(c.name));
    f.host(eprosima::fastrtps::fixed_string<31>(c.host));
    f.vendor(eprosima::fastrtps::fixed_string<15>(c.vendor));
    f.pid(c.pid);
    f.lifecycle(c.lifecycle);
    f.stamp_ns(c.stamp_ns);
    f.uptime_s(c.uptime_s);
    f.cycles(c.cycles);
    f.rate_hz(c.rate_hz);
    f.lateness_p50_us(c.lateness_p50_us);
    f.lateness_p99_us(c.lateness_p99_us);
    f.lateness_max_us(c.lateness_max_us);
    f.compute_p50_us(c.compute_p50_us);
    f.compute_max_us(c.compute_max_us);
    f.deadline_misses(c.deadline_misses);
    f.sequence_gaps(c.sequence_gaps);
    f.cpu_percent(c.cpu_percent);
    f.detail(eprosima::fastrtps::fixed_string<95>(c.detail));
    f.inputs(eprosima::fastrtps::fixed_string<127>(c.inputs));
    return f;
  }
  static C from_fast(const Fast& f) {
    C c{};
    set_string(c.device, f.device().c_str());
    set_string(c.name, f.name().c_str());
    set_string(c.host, f.host().c_str());
    set_string(c.vendor, f.vendor().c_str());
    c.pid = f.pid();
    c.lifecycle = f.lifecycle();
    c.stamp_ns = f.stamp_ns();
    c.uptime_s = f.uptime_s();
    c.cycles = f.cycles();
    c.rate_hz = f.rate_hz();
    c.lateness_p50_us = f.lateness_p50_us();
    c.lateness_p99_us = f.lateness_p99_us();
    c.lateness_max_us = f.lateness_max_us();
    c.compute_p50_us = f.compute_p50_us();
    c.compute_max_us = f.compute_max_us();
    c.deadline_misses = f.deadline_misses();
    c.sequence_gaps = f.sequence_gaps();
    c.cpu_percent = f.cpu_percent();
    set_string(c.detail, f.detail().c_str());
    set_string(c.inputs, f.inputs().c_str());
    return c;
  }
  static void expect_same(const C& a, const C& b) {
    EXPECT_STREQ(a.device, b.device);
    EXPECT_STREQ(a.name, b.name);
    EXPECT_STREQ(a.host, b.host);
    EXPECT_STREQ(a.vendor, b.vendor);
    EXPECT_EQ(a.pid, b.pid);
    EXPECT_EQ(a.lifecycle, b.lifecycle);
    EXPECT_EQ(a.stamp_ns, b.stamp_ns);
    EXPECT_EQ(a.uptime_s, b.uptime_s);
    EXPECT_EQ(a.cycles, b.cycles);
    EXPECT_EQ(a.rate_hz, b.rate_hz);
    EXPECT_EQ(a.lateness_p50_us, b.lateness_p50_us);
    EXPECT_EQ(a.lateness_p99_us, b.lateness_p99_us);
    EXPECT_EQ(a.lateness_max_us, b.lateness_max_us);
    EXPECT_EQ(a.compute_p50_us, b.compute_p50_us);
    EXPECT_EQ(a.compute_max_us, b.compute_max_us);
    EXPECT_EQ(a.deadline_misses, b.deadline_misses);
    EXPECT_EQ(a.sequence_gaps, b.sequence_gaps);
    EXPECT_EQ(a.cpu_percent, b.cpu_percent);
    EXPECT_STREQ(a.detail, b.detail);
    EXPECT_STREQ(a.inputs, b.inputs);
  }
  static uint64_t index_of(const C& c) { return c.cycles - kSeqBase; }
};

struct SafetyStateCase {
  using C = exo_SafetyState;
  using Fast = exo::SafetyState;
  using FastType = exo::SafetyStatePubSubType;
  static const dds_topic_descriptor_t& desc() { return exo_SafetyState_desc; }
  static C make(int i, unsigned char fill = 0xA5) {
    C c;
    std::memset(&c, fill, sizeof c);
    // Instances keyed by device: sample 0's at the bound, sample 1 a lone device's (""), sample 2
    // a short one (a key under 16 bytes, sent unhashed).
    set_string(c.device, i == 0 ? text(i, 'v', 31) : i == 1 ? std::string() : i == 2 ? "k" : "knee-" + std::to_string(i % 2));
    c.seq = kSeqBase + static_cast<uint64_t>(i);
    c.stamp_ns = 1'700'000'000'000'000'000LL + i;
    c.level = static_cast<uint8_t>(i % 4);
    c.latched = i % 2 != 0;
    set_string(c.cause, i == 0 ? text(i, 'c', 95) : "stream exo/joint_state from exo-sim silent");
    set_string(c.source, i == 0 ? text(i, 's', 31) : i == 1 ? std::string() : "exo-sim");
    return c;
  }
  static Fast to_fast(const C& c) {
    Fast f;
    f.device(eprosima::fastrtps::fixed_string<31>(c.device));
    f.seq(c.seq);
    f.stamp_ns(c.stamp_ns);
    f.level(c.level);
    f.latched(c.latched);
    f.cause(eprosima::fastrtps::fixed_string<95>(c.cause));
    f.source(eprosima::fastrtps::fixed_string<31>(c.source));
    return f;
  }
  static C from_fast(const Fast& f) {
    C c{};
    set_string(c.device, f.device().c_str());
    c.seq = f.seq();
    c.stamp_ns = f.stamp_ns();
    c.level = f.level();
    c.latched = f.latched();
    set_string(c.cause, f.cause().c_str());
    set_string(c.source, f.source().c_str());
    return c;
  }
  static void expect_same(const C& a, const C& b) {
    EXPECT_STREQ(a.device, b.device);
    EXPECT_EQ(a.seq, b.seq);
    EXPECT_EQ(a.stamp_ns, b.stamp_ns);
    EXPECT_EQ(a.level, b.level);
    EXPECT_EQ(a.latched, b.latched);
    EXPECT_STREQ(a.cause, b.cause);
    EXPECT_STREQ(a.source, b.source);
  }
  static uint64_t index_of(const C& c) { return c.seq - kSeqBase; }
};

struct SafetyEventCase {
  using C = exo_SafetyEvent;
  using Fast = exo::SafetyEvent;
  using FastType = exo::SafetyEventPubSubType;
  static const dds_topic_descriptor_t& desc() { return exo_SafetyEvent_desc; }
  static C make(int i, unsigned char fill = 0xA5) {
    C c;
    std::memset(&c, fill, sizeof c);
    set_string(c.device, i == 0 ? text(i, 'v', 31) : i == 1 ? std::string() : "knee-" + std::to_string(i));
    c.seq = kSeqBase + static_cast<uint64_t>(i);
    c.stamp_ns = 1'700'000'000'123'456'789LL + i;
    c.from_level = static_cast<uint8_t>(i % 4);
    c.to_level = static_cast<uint8_t>(3 - i % 4);
    set_string(c.cause, i == 0 ? text(i, 'c', 95) : "joint_state silent " + std::to_string(i) + " ms");
    set_string(c.source, i == 0 ? std::string() : "safety-supervisor");
    set_string(c.detail, i == 0 ? text(i, 'e', 127) : text(i, 'f', static_cast<size_t>(3 * i)));
    c.request_id = 0xCAFEBABE00000000ULL + static_cast<uint64_t>(i);
    return c;
  }
  static Fast to_fast(const C& c) {
    Fast f;
    f.device(eprosima::fastrtps::fixed_string<31>(c.device));
    f.seq(c.seq);
    f.stamp_ns(c.stamp_ns);
    f.from_level(c.from_level);
    f.to_level(c.to_level);
    f.cause(eprosima::fastrtps::fixed_string<95>(c.cause));
    f.source(eprosima::fastrtps::fixed_string<31>(c.source));
    f.detail(eprosima::fastrtps::fixed_string<127>(c.detail));
    f.request_id(c.request_id);
    return f;
  }
  static C from_fast(const Fast& f) {
    C c{};
    set_string(c.device, f.device().c_str());
    c.seq = f.seq();
    c.stamp_ns = f.stamp_ns();
    c.from_level = f.from_level();
    c.to_level = f.to_level();
    set_string(c.cause, f.cause().c_str());
    set_string(c.source, f.source().c_str());
    set_string(c.detail, f.detail().c_str());
    c.request_id = f.request_id();
    return c;
  }
  static void expect_same(const C& a, const C& b) {
    EXPECT_STREQ(a.device, b.device);
    EXPECT_EQ(a.seq, b.seq);
    EXPECT_EQ(a.stamp_ns, b.stamp_ns);
    EXPECT_EQ(a.from_level, b.from_level);
    EXPECT_EQ(a.to_level, b.to_level);
    EXPECT_STREQ(a.cause, b.cause);
    EXPECT_STREQ(a.source, b.source);
    EXPECT_STREQ(a.detail, b.detail);
    EXPECT_EQ(a.request_id, b.request_id);
  }
  static uint64_t index_of(const C& c) { return c.seq - kSeqBase; }
};

struct OperatorCommandCase {
  using C = exo_OperatorCommand;
  using Fast = exo::OperatorCommand;
  using FastType = exo::OperatorCommandPubSubType;
  static const dds_topic_descriptor_t& desc() { return exo_OperatorCommand_desc; }
  static C make(int i, unsigned char fill = 0xA5) {
    C c;
    std::memset(&c, fill, sizeof c);
    c.request_id = kSeqBase + static_cast<uint64_t>(i);
    c.stamp_ns = -42LL - i;
    c.kind = static_cast<uint8_t>(i % 4);
    set_string(c.operator_name, i == 0 ? text(i, 'o', 31) : "op" + std::to_string(i));
    set_string(c.reason, i == 0 ? text(i, 'r', 127) : std::string());
    set_string(c.target, i == 0 ? std::string() : "controller");
    set_string(c.name, "stiffness_" + std::to_string(i));
    c.value = dv(i, 1);
    return c;
  }
  static Fast to_fast(const C& c) {
    Fast f;
    f.request_id(c.request_id);
    f.stamp_ns(c.stamp_ns);
    f.kind(c.kind);
    f.operator_name(eprosima::fastrtps::fixed_string<31>(c.operator_name));
    f.reason(eprosima::fastrtps::fixed_string<127>(c.reason));
    f.target(eprosima::fastrtps::fixed_string<31>(c.target));
    f.name(eprosima::fastrtps::fixed_string<31>(c.name));
    f.value(c.value);
    return f;
  }
  static C from_fast(const Fast& f) {
    C c{};
    c.request_id = f.request_id();
    c.stamp_ns = f.stamp_ns();
    c.kind = f.kind();
    set_string(c.operator_name, f.operator_name().c_str());
    set_string(c.reason, f.reason().c_str());
    set_string(c.target, f.target().c_str());
    set_string(c.name, f.name().c_str());
    c.value = f.value();
    return c;
  }
  static void expect_same(const C& a, const C& b) {
    EXPECT_EQ(a.request_id, b.request_id);
    EXPECT_EQ(a.stamp_ns, b.stamp_ns);
    EXPECT_EQ(a.kind, b.kind);
    EXPECT_STREQ(a.operator_name, b.operator_name);
    EXPECT_STREQ(a.reason, b.reason);
    EXPECT_STREQ(a.target, b.target);
    EXPECT_STREQ(a.name, b.name);
    EXPECT_EQ(a.value, b.value);
  }
  static uint64_t index_of(const C& c) { return c.request_id - kSeqBase; }
};

using MessageCases = ::testing::Types<JointStateCase, HumanEstimateCase, ServiceStatusCase, SafetyStateCase,
                                      SafetyEventCase, OperatorCommandCase, EmgFrameCase>;

struct CaseNames {
  template <class T>
  static std::string GetName(int) {
    if (std::is_same_v<T, JointStateCase>) return "JointState";
    if (std::is_same_v<T, HumanEstimateCase>) return "HumanEstimate";
    if (std::is_same_v<T, ServiceStatusCase>) return "ServiceStatus";
    if (std::is_same_v<T, SafetyStateCase>) return "SafetyState";
    if (std::is_same_v<T, SafetyEventCase>) return "SafetyEvent";
    if (std::is_same_v<T, OperatorCommandCase>) return "OperatorCommand";
    return "EmgFrame";
  }
};

// ---- encoders ----

std::string hex(const Bytes& b) {
  std::string s;
  char buf[4];
  for (size_t i = 0; i < b.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%02x", b[i]);
    s += buf;
    s += (i % 16 == 15) ? '\n' : ' ';
  }
  return s;
}

// The Cyclone way: CDR_LE encapsulation header, then Cyclone's stream writer over the idlc ops.
Bytes cyclone_stream_bytes(const dds_topic_descriptor_t& desc, const void* sample) {
  dds_ostreamLE_t os;
  dds_ostreamLE_init(&os, 0, 1 /* XCDR1: CDR_ENC_VERSION_1 */);
  dds_stream_writeLE(&os, static_cast<const char*>(sample), desc.m_ops);
  Bytes b(4 + size_t{os.x.m_index});
  b[1] = 0x01;  // 00 01 00 00: CDR_LE, no options
  if (os.x.m_index > 0) std::memcpy(b.data() + 4, os.x.m_buffer, os.x.m_index);
  dds_ostreamLE_fini(&os);
  return b;
}

template <class Case>
Bytes fastddsgen_bytes(const typename Case::C& c) {
  typename Case::Fast f = Case::to_fast(c);
  typename Case::FastType type;
  SerializedPayload_t payload(type.m_typeSize);
  EXPECT_TRUE(type.serialize(&f, &payload));
  return Bytes(payload.data, payload.data + payload.length);
}

template <class Case>
bool fastddsgen_decode(const Bytes& b, typename Case::C& out) {
  typename Case::FastType type;
  SerializedPayload_t payload(static_cast<uint32_t>(b.size()));
  std::memcpy(payload.data, b.data(), b.size());
  payload.length = static_cast<uint32_t>(b.size());
  typename Case::Fast f;
  if (!type.deserialize(&payload, &f)) return false;
  out = Case::from_fast(f);
  return true;
}

// A Cyclone domain on loopback without peers: its writer delivers to its own reader only, and
// dds_takecdr hands back the writer's serdata, i.e. exactly the bytes Cyclone sends.
class LocalCyclone {
 public:
  LocalCyclone(const dds_topic_descriptor_t& desc, const std::string& topic) {
    domain_ = dds_create_domain(kDomainFastToCyclone,
                                "<CycloneDDS><Domain id=\"any\"><General><Interfaces>"
                                "<NetworkInterface name=\"lo\"/></Interfaces>"
                                "<AllowMulticast>false</AllowMulticast></General></Domain></CycloneDDS>");
    pp_ = dds_create_participant(kDomainFastToCyclone, nullptr, nullptr);
    topic_ = dds_create_topic(pp_, &desc, topic.c_str(), nullptr, nullptr);
    dds_qos_t* q = dds_create_qos();
    dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
    dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
    writer_ = dds_create_writer(pp_, topic_, q, nullptr);
    reader_ = dds_create_reader(pp_, topic_, q, nullptr);
    dds_delete_qos(q);
  }
  ~LocalCyclone() {
    if (pp_ > 0) dds_delete(pp_);
    if (domain_ > 0) dds_delete(domain_);
  }
  bool ok() const { return pp_ > 0 && topic_ > 0 && writer_ > 0 && reader_ > 0; }

  // Writes the sample and returns the serdata the reader got (caller unrefs), nullptr if none.
  ddsi_serdata* write_and_take(const void* sample) {
    if (dds_write(writer_, sample) < 0) return nullptr;
    ddsi_serdata* sd = nullptr;
    dds_sample_info_t info;
    for (int tries = 0; tries < 200; ++tries) {
      if (dds_takecdr(reader_, &sd, 1, &info, DDS_ANY_STATE) == 1) return sd;
      std::this_thread::sleep_for(5ms);
    }
    return nullptr;
  }

 private:
  dds_entity_t domain_ = 0, pp_ = 0, topic_ = 0, writer_ = 0, reader_ = 0;
};

Bytes serdata_bytes(ddsi_serdata* sd) {
  Bytes b(ddsi_serdata_size(sd));
  ddsi_serdata_to_ser(sd, 0, b.size(), b.data());
  return b;
}

// ---- byte-level comparison ----

template <class Case>
class wire_format_bytes : public ::testing::Test {};
TYPED_TEST_SUITE(wire_format_bytes, MessageCases, CaseNames);

TYPED_TEST(wire_format_bytes, CycloneStreamBytesEqualFastddsgenBytes) {
  for (int i : {0, 1, 2, 7, 19}) {
    SCOPED_TRACE("sample " + std::to_string(i));
    const auto c = TypeParam::make(i);
    const Bytes cyc = cyclone_stream_bytes(TypeParam::desc(), &c);
    const Bytes fast = fastddsgen_bytes<TypeParam>(c);
    ASSERT_GE(fast.size(), 4u);
    EXPECT_EQ(fast[0], 0x00);
    EXPECT_EQ(fast[1], 0x01);  // CDR_LE
    EXPECT_EQ(cyc.size(), fast.size());
    EXPECT_EQ(cyc, fast) << "cyclone:\n" << hex(cyc) << "\nfastddsgen:\n" << hex(fast);
  }
}

TYPED_TEST(wire_format_bytes, EncodingStopsAtStringTerminator) {
  // make() fills the structs with 0xA5 before setting the fields: the encoding must not depend
  // on bytes past a string's terminator or on padding.
  auto a = TypeParam::make(3);
  typename TypeParam::C b{};
  b = TypeParam::from_fast(TypeParam::to_fast(a));  // zero-filled copy of the same values
  TypeParam::expect_same(a, b);
  EXPECT_EQ(cyclone_stream_bytes(TypeParam::desc(), &a), cyclone_stream_bytes(TypeParam::desc(), &b));
}

TYPED_TEST(wire_format_bytes, FastddsgenDecodesCycloneBytes) {
  for (int i : {0, 1, 5}) {
    SCOPED_TRACE("sample " + std::to_string(i));
    const auto c = TypeParam::make(i);
    typename TypeParam::C got{};
    ASSERT_TRUE(fastddsgen_decode<TypeParam>(cyclone_stream_bytes(TypeParam::desc(), &c), got));
    TypeParam::expect_same(c, got);
  }
}

TYPED_TEST(wire_format_bytes, CycloneStreamReaderDecodesFastddsgenBytes) {
  // The decoding half of the runtime's generic Fast DDS type: normalise, then stream-read.
  for (int i : {0, 1, 5}) {
    SCOPED_TRACE("sample " + std::to_string(i));
    const auto c = TypeParam::make(i);
    Bytes fast = fastddsgen_bytes<TypeParam>(c);
    ASSERT_GT(fast.size(), 4u);
    char* body = reinterpret_cast<char*>(fast.data() + 4);
    const auto size = static_cast<uint32_t>(fast.size() - 4);
    uint32_t off = 0;
    ASSERT_NE(dds_stream_normalize_data(body, &off, size, false, 1, TypeParam::desc().m_ops), nullptr);
    EXPECT_EQ(off, size);  // every byte belongs to the sample
    dds_istream_t is{};
    is.m_buffer = reinterpret_cast<const unsigned char*>(body);
    is.m_size = size;
    is.m_xcdr_version = 1;
    typename TypeParam::C got{};
    dds_stream_read(&is, reinterpret_cast<char*>(&got), TypeParam::desc().m_ops);
    TypeParam::expect_same(c, got);
  }
}

TYPED_TEST(wire_format_bytes, CycloneSerdataEqualsFastddsgenBytesUpToPadding) {
  const std::string topic = "wire_test/serdata/" + CaseNames::GetName<TypeParam>(0) + "/" +
                            std::to_string(::getpid());
  LocalCyclone cyc(TypeParam::desc(), topic);
  ASSERT_TRUE(cyc.ok());
  for (int i : {0, 1, 2, 7}) {
    SCOPED_TRACE("sample " + std::to_string(i));
    // Zero-filled: for types whose memory layout is their XCDR1 layout (JointState) Cyclone
    // copies the struct as a block, alignment padding included, so the padding bytes on the
    // wire are whatever the sample's padding holds. Readers ignore them.
    const auto c = TypeParam::make(i, 0x00);
    ddsi_serdata* sd = cyc.write_and_take(&c);
    ASSERT_NE(sd, nullptr);
    const Bytes wire = serdata_bytes(sd);
    const Bytes fast = fastddsgen_bytes<TypeParam>(c);
    // Cyclone pads the payload to a multiple of 4 and records the padding in the options field
    // (the low 2 bits, RTPS 2.3+ 10.2); fastddsgen (Fast CDR 1) does neither. Everything else,
    // the encapsulation kind and the CDR body, is the same byte for byte.
    ASSERT_GE(wire.size(), fast.size());
    EXPECT_EQ(wire.size() % 4, 0u);
    const size_t pad = wire.size() - fast.size();
    EXPECT_LT(pad, 4u);
    EXPECT_EQ(wire[0], fast[0]);
    EXPECT_EQ(wire[1], fast[1]);
    EXPECT_EQ(wire[3] & 0x3u, pad) << "options " << int{wire[2]} << " " << int{wire[3]};
    EXPECT_TRUE(std::equal(fast.begin() + 4, fast.end(), wire.begin() + 4))
        << "cyclone serdata:\n" << hex(wire) << "\nfastddsgen:\n" << hex(fast);
    for (size_t k = fast.size(); k < wire.size(); ++k) EXPECT_EQ(wire[k], 0) << "padding byte " << k;

    // And Cyclone's own deserialiser accepts fastddsgen's bytes (what a Cyclone reader does with
    // a sample from a Fast DDS writer using the generated type).
    Bytes fast_copy = fast;
    ddsrt_iovec_t iov;
    iov.iov_base = fast_copy.data();
    iov.iov_len = static_cast<ddsrt_iov_len_t>(fast_copy.size());
    ddsi_serdata* from_fast = ddsi_serdata_from_ser_iov(sd->type, SDK_DATA, 1, &iov, fast_copy.size());
    ASSERT_NE(from_fast, nullptr);
    typename TypeParam::C got{};
    EXPECT_TRUE(ddsi_serdata_to_sample(from_fast, &got, nullptr, nullptr));
    TypeParam::expect_same(c, got);
    ddsi_serdata_unref(from_fast);
    ddsi_serdata_unref(sd);

    // fastddsgen decodes what a Cyclone writer really sends (padding, options, whatever the
    // struct padding held) into the same values.
    const auto dirty = TypeParam::make(i);  // 0xA5 in every padding byte
    ddsi_serdata* sd2 = cyc.write_and_take(&dirty);
    ASSERT_NE(sd2, nullptr);
    typename TypeParam::C decoded{};
    EXPECT_TRUE(fastddsgen_decode<TypeParam>(serdata_bytes(sd2), decoded));
    TypeParam::expect_same(dirty, decoded);
    ddsi_serdata_unref(sd2);
  }
}

// ---- real DDS, both vendors in this process ----

std::string unique_topic(const std::string& type, const char* direction) {
  return "wire_test/" + type + "/" + direction + "/" + std::to_string(::getpid());
}

bool wait_until(const std::function<bool()>& pred, std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (!pred()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(10ms);
  }
  return true;
}

template <class C>
class Inbox {
 public:
  void push(const C& c) {
    std::lock_guard lk(mu_);
    got_.push_back(c);
    cv_.notify_all();
  }
  bool wait_for(size_t n, std::chrono::milliseconds timeout) {
    std::unique_lock lk(mu_);
    return cv_.wait_for(lk, timeout, [&] { return got_.size() >= n; });
  }
  std::vector<C> snapshot() {
    std::lock_guard lk(mu_);
    return got_;
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<C> got_;
};

// The runtime's default discovery: loopback, unicast peer 127.0.0.1. (A plain function: GCC 12
// crashes on `{}` for this argument inside a template.)
std::unique_ptr<exo::rt::Participant> make_participant(exo::rt::Vendor vendor, uint32_t domain) {
  const exo::rt::DiscoveryConfig discovery;
  return exo::rt::Participant::create(vendor, domain, discovery);
}

exo::rt::TopicQos reliable_qos() {
  exo::rt::TopicQos q;
  q.reliable = true;
  q.history_depth = 100;
  return q;
}

// Every sent sample arrived once, equal field by field (matched by its index field, so the
// order across instances of a keyed topic does not matter).
template <class Case>
void expect_all_received(const std::vector<typename Case::C>& sent, const std::vector<typename Case::C>& got) {
  EXPECT_EQ(got.size(), sent.size());
  std::vector<int> seen(sent.size(), 0);
  for (const auto& g : got) {
    const uint64_t idx = Case::index_of(g);
    ASSERT_LT(idx, sent.size()) << "a sample that was never sent";
    ++seen[idx];
    SCOPED_TRACE("sample " + std::to_string(idx));
    Case::expect_same(sent[idx], g);
  }
  for (size_t i = 0; i < seen.size(); ++i) EXPECT_EQ(seen[i], 1) << "sample " << i;
}

// Writes kSamples samples once both ends matched, 5 ms apart; returns what was sent. Both ends:
// a volatile reader only gets samples written after it matched the writer, and the two sides'
// discovery can finish seconds apart (a lost SEDP announcement waits for the next heartbeat).
template <class Case, class WriteFn, class MatchedFn>
std::vector<typename Case::C> write_samples(WriteFn write, MatchedFn matched) {
  std::vector<typename Case::C> sent;
  if (!wait_until(matched, 10s)) {
    ADD_FAILURE() << "writer and reader did not match within 10 s";
    return sent;
  }
  std::this_thread::sleep_for(300ms);  // let the reader side finish matching the writer
  for (int i = 0; i < kSamples; ++i) {
    sent.push_back(Case::make(i));
    EXPECT_TRUE(write(sent.back())) << "write " << i;
    std::this_thread::sleep_for(5ms);
  }
  return sent;
}

template <class Case>
void runtime_round_trip(exo::rt::Vendor writer_vendor, exo::rt::Vendor reader_vendor, uint32_t domain,
                        const char* direction) {
  using C = typename Case::C;
  const std::string topic = unique_topic(CaseNames::GetName<Case>(0), direction);
  auto writer_pp = make_participant(writer_vendor, domain);
  auto reader_pp = make_participant(reader_vendor, domain);
  Inbox<C> inbox;
  auto reader = exo::rt::make_reader<C>(*reader_pp, topic, reliable_qos(),
                                        [&](const C& c, const exo::rt::SampleMeta&) { inbox.push(c); });
  auto writer = exo::rt::make_writer<C>(*writer_pp, topic, reliable_qos());
  const auto sent = write_samples<Case>([&](const C& c) { return writer.write(c); },
                                        [&] {
                                          return writer.raw().matched_readers() >= 1 &&
                                                 reader.raw().matched_writers() >= 1;
                                        });
  if (sent.empty()) return;
  EXPECT_TRUE(inbox.wait_for(sent.size(), 5s)) << "received " << inbox.snapshot().size();
  expect_all_received<Case>(sent, inbox.snapshot());
}

// A plain Fast DDS participant configured as the runtime's (UDPv4 on 127.0.0.1, unicast peer).
class PlainFastParticipant {
 public:
  explicit PlainFastParticipant(uint32_t domain) {
    fdds::DomainParticipantQos pq = fdds::PARTICIPANT_QOS_DEFAULT;
    pq.name("wire-test");
    pq.transport().use_builtin_transports = false;
    auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
    udp->maxInitialPeersRange = 40;
    udp->interfaceWhiteList.emplace_back("127.0.0.1");
    pq.transport().user_transports.push_back(udp);
    eprosima::fastrtps::rtps::Locator_t loc;
    eprosima::fastrtps::rtps::IPLocator::setIPv4(loc, "127.0.0.1");
    pq.wire_protocol().builtin.initialPeersList.push_back(loc);
    pp_ = fdds::DomainParticipantFactory::get_instance()->create_participant(domain, pq);
  }
  ~PlainFastParticipant() {
    if (pp_ == nullptr) return;
    pp_->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(pp_);
  }
  fdds::DomainParticipant* get() { return pp_; }

  template <class QosT>
  static void reliable_volatile(QosT& q) {
    q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
    q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    q.history().depth = 100;
    q.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
    q.data_sharing().off();
  }

 private:
  fdds::DomainParticipant* pp_ = nullptr;
};

// Keeps every sample a fastddsgen-typed reader takes.
template <class Case>
class GeneratedListener : public fdds::DataReaderListener {
 public:
  explicit GeneratedListener(Inbox<typename Case::C>& inbox) : inbox_(inbox) {}
  void on_data_available(fdds::DataReader* reader) override {
    typename Case::Fast f;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&f, &info) == ReturnCode_t::RETCODE_OK)
      if (info.valid_data) inbox_.push(Case::from_fast(f));
  }

 private:
  Inbox<typename Case::C>& inbox_;
};

template <class Case>
class wire_format_dds : public ::testing::Test {};
TYPED_TEST_SUITE(wire_format_dds, MessageCases, CaseNames);

TYPED_TEST(wire_format_dds, FastDdsWriterToCycloneReaderDeliversEqualSamples) {
  runtime_round_trip<TypeParam>(exo::rt::Vendor::FastDds, exo::rt::Vendor::Cyclone,
                                kDomainFastToCyclone, "fast_to_cyclone");
}

TYPED_TEST(wire_format_dds, CycloneWriterToFastDdsReaderDeliversEqualSamples) {
  runtime_round_trip<TypeParam>(exo::rt::Vendor::Cyclone, exo::rt::Vendor::FastDds,
                                kDomainCycloneToFast, "cyclone_to_fast");
}

// The runtime's generic Fast DDS type decodes what fastddsgen's generated type encodes.
TYPED_TEST(wire_format_dds, FastddsgenWriterToRuntimeFastDdsReaderDeliversEqualSamples) {
  using C = typename TypeParam::C;
  const std::string topic = unique_topic(CaseNames::GetName<TypeParam>(0), "fastddsgen_to_runtime");
  PlainFastParticipant plain(kDomainFastToCyclone);
  ASSERT_NE(plain.get(), nullptr);
  fdds::TypeSupport ts(new typename TypeParam::FastType());
  ASSERT_EQ(ts.register_type(plain.get()), ReturnCode_t::RETCODE_OK);
  EXPECT_EQ(ts.get_type_name(), TypeParam::desc().m_typename);  // same type name on both sides
  fdds::Topic* t = plain.get()->create_topic(topic, ts.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  ASSERT_NE(t, nullptr);
  fdds::Publisher* pub = plain.get()->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  fdds::DataWriterQos wq = fdds::DATAWRITER_QOS_DEFAULT;
  PlainFastParticipant::reliable_volatile(wq);
  fdds::DataWriter* w = pub->create_datawriter(t, wq);
  ASSERT_NE(w, nullptr);

  auto runtime_pp = make_participant(exo::rt::Vendor::FastDds, kDomainFastToCyclone);
  Inbox<C> inbox;
  auto reader = exo::rt::make_reader<C>(*runtime_pp, topic, reliable_qos(),
                                        [&](const C& c, const exo::rt::SampleMeta&) { inbox.push(c); });
  const auto sent = write_samples<TypeParam>(
      [&](const C& c) {
        typename TypeParam::Fast f = TypeParam::to_fast(c);
        return w->write(&f);
      },
      [&] {
        fdds::PublicationMatchedStatus st;
        w->get_publication_matched_status(st);
        return st.current_count >= 1 && reader.raw().matched_writers() >= 1;
      });
  if (sent.empty()) return;
  EXPECT_TRUE(inbox.wait_for(sent.size(), 5s)) << "received " << inbox.snapshot().size();
  expect_all_received<TypeParam>(sent, inbox.snapshot());
}

// fastddsgen's generated type decodes what the runtime's generic Fast DDS type encodes.
TYPED_TEST(wire_format_dds, RuntimeFastDdsWriterToFastddsgenReaderDeliversEqualSamples) {
  using C = typename TypeParam::C;
  const std::string topic = unique_topic(CaseNames::GetName<TypeParam>(0), "runtime_to_fastddsgen");
  Inbox<C> inbox;
  GeneratedListener<TypeParam> listener(inbox);
  PlainFastParticipant plain(kDomainCycloneToFast);
  ASSERT_NE(plain.get(), nullptr);
  fdds::TypeSupport ts(new typename TypeParam::FastType());
  ASSERT_EQ(ts.register_type(plain.get()), ReturnCode_t::RETCODE_OK);
  fdds::Topic* t = plain.get()->create_topic(topic, ts.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  ASSERT_NE(t, nullptr);
  fdds::Subscriber* sub = plain.get()->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  fdds::DataReaderQos rq = fdds::DATAREADER_QOS_DEFAULT;
  PlainFastParticipant::reliable_volatile(rq);
  fdds::DataReader* r = sub->create_datareader(t, rq, &listener);
  ASSERT_NE(r, nullptr);

  auto runtime_pp = make_participant(exo::rt::Vendor::FastDds, kDomainCycloneToFast);
  auto writer = exo::rt::make_writer<C>(*runtime_pp, topic, reliable_qos());
  const auto sent = write_samples<TypeParam>([&](const C& c) { return writer.write(c); }, [&] {
    fdds::SubscriptionMatchedStatus st;
    r->get_subscription_matched_status(st);
    return writer.raw().matched_readers() >= 1 && st.current_count >= 1;
  });
  if (sent.empty()) return;
  EXPECT_TRUE(inbox.wait_for(sent.size(), 5s)) << "received " << inbox.snapshot().size();
  expect_all_received<TypeParam>(sent, inbox.snapshot());
  r->set_listener(nullptr);
}



// ---- key hashes: ServiceStatus (keyed by device and name), SafetyState (by device) ----
// The key hash travels with every sample (Fast DDS sends it inline) and identifies the instance.
// The runtime's Fast DDS writers must send the one Cyclone computes for the same key. (Not
// fastddsgen's: Fast DDS 2.9's generated getKey MD5-hashes any key whose *maximum* size exceeds
// 16 bytes, while Cyclone 0.10 sends short keys of a string<31> unhashed; the stack never puts
// fastddsgen's keyed types on the wire.)

using KeyHash = std::array<uint8_t, 16>;

std::string hex(const KeyHash& k) { return hex(Bytes(k.begin(), k.end())); }

template <class Case>
KeyHash cyclone_keyhash(LocalCyclone& cyc, const typename Case::C& c) {
  KeyHash k{};
  ddsi_serdata* sd = cyc.write_and_take(&c);
  EXPECT_NE(sd, nullptr);
  if (sd == nullptr) return k;
  ddsi_keyhash kh;
  ddsi_serdata_get_keyhash(sd, &kh, false);
  ddsi_serdata_unref(sd);
  std::memcpy(k.data(), kh.value, 16);
  return k;
}

// Keeps the instance handle (the key hash the writer sent) of every sample a reader takes, by
// the sample's index.
template <class Case>
class KeyHashListener : public fdds::DataReaderListener {
 public:
  void on_data_available(fdds::DataReader* reader) override {
    typename Case::Fast f;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&f, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      KeyHash k{};
      for (size_t i = 0; i < 16; ++i) k[i] = info.instance_handle.value[i];
      std::lock_guard lk(mu_);
      got_.emplace_back(Case::index_of(Case::from_fast(f)), k);
    }
  }
  std::vector<std::pair<uint64_t, KeyHash>> snapshot() {
    std::lock_guard lk(mu_);
    return got_;
  }

 private:
  std::mutex mu_;
  std::vector<std::pair<uint64_t, KeyHash>> got_;
};

template <class Case>
class wire_format_keyhash : public ::testing::Test {};
using KeyedCases = ::testing::Types<ServiceStatusCase, SafetyStateCase>;
struct KeyedCaseNames {
  template <class T>
  static std::string GetName(int) {
    return std::is_same_v<T, ServiceStatusCase> ? "ServiceStatus" : "SafetyState";
  }
};
TYPED_TEST_SUITE(wire_format_keyhash, KeyedCases, KeyedCaseNames);

TYPED_TEST(wire_format_keyhash, RuntimeFastDdsWriterSendsTheKeyHashCycloneComputes) {
  using C = typename TypeParam::C;
  const std::string topic = unique_topic(CaseNames::GetName<TypeParam>(0), "keyhash");
  KeyHashListener<TypeParam> listener;
  PlainFastParticipant plain(kDomainCycloneToFast);
  ASSERT_NE(plain.get(), nullptr);
  fdds::TypeSupport ts(new typename TypeParam::FastType());
  ASSERT_EQ(ts.register_type(plain.get()), ReturnCode_t::RETCODE_OK);
  fdds::Topic* t = plain.get()->create_topic(topic, ts.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  ASSERT_NE(t, nullptr);
  fdds::Subscriber* sub = plain.get()->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  fdds::DataReaderQos rq = fdds::DATAREADER_QOS_DEFAULT;
  PlainFastParticipant::reliable_volatile(rq);
  fdds::DataReader* r = sub->create_datareader(t, rq, &listener);
  ASSERT_NE(r, nullptr);

  auto runtime_pp = make_participant(exo::rt::Vendor::FastDds, kDomainCycloneToFast);
  auto writer = exo::rt::make_writer<C>(*runtime_pp, topic, reliable_qos());
  ASSERT_TRUE(wait_until(
      [&] {
        fdds::SubscriptionMatchedStatus st;
        r->get_subscription_matched_status(st);
        return writer.raw().matched_readers() >= 1 && st.current_count >= 1;
      },
      10s));
  std::this_thread::sleep_for(300ms);
  // Three instances: a key at the bound, a lone device's (""), a short one (ServiceStatus's keys
  // of device and name are over 16 bytes in big-endian CDR all three, so MD5 for everyone;
  // SafetyState's "" and "k" are under 16, sent as they are).
  std::vector<C> sent;
  for (int i : {0, 1, 2}) {
    sent.push_back(TypeParam::make(i, 0x00));
    EXPECT_TRUE(writer.write(sent.back()));
  }
  ASSERT_TRUE(wait_until([&] { return listener.snapshot().size() >= sent.size(); }, 5s))
      << "received " << listener.snapshot().size();
  r->set_listener(nullptr);

  LocalCyclone cyc(TypeParam::desc(), "wire_test/keyhash/" + std::to_string(::getpid()));
  ASSERT_TRUE(cyc.ok());
  const auto got = listener.snapshot();
  EXPECT_EQ(got.size(), sent.size());
  for (const auto& [index, key] : got) {
    SCOPED_TRACE("sample " + std::to_string(index));
    ASSERT_LT(index, sent.size());
    const KeyHash expected = cyclone_keyhash<TypeParam>(cyc, sent[index]);
    EXPECT_EQ(key, expected) << "runtime fastdds " << hex(key) << "\ncyclone " << hex(expected);
  }
  // Different keys, different instances.
  ASSERT_EQ(got.size(), 3u);
  EXPECT_NE(got[0].second, got[1].second);
  EXPECT_NE(got[1].second, got[2].second);
}

}  // namespace
