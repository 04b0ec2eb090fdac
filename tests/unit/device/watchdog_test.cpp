// The actuator-side watchdog: every rule of evaluate(), the timeout boundaries, describe_trips,
// and torque off within command_timeout + 1 ms of the last command on a simulated 1 kHz clock.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>

#include "exo/device/watchdog.hpp"

namespace exo::device {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr uint8_t kMotorOff = 0, kMotorTorque = 1;
constexpr uint8_t kLevelOk = 0, kLevelWarning = 1, kLevelControlledStop = 2, kLevelEStop = 3;

// A fresh torque command of 12.5 Nm under a live supervisor at level ok, at t = 10 s.
WatchdogInput healthy() {
  WatchdogInput in;
  in.started_ns = 9'000 * kMs;
  in.now_ns = 10'000 * kMs;
  in.have_command = true;
  in.command_arrival_ns = in.now_ns - 1 * kMs;
  in.motor_mode = kMotorTorque;
  in.torque_ref_nm = 12.5;
  in.have_safety_state = true;
  in.safety_arrival_ns = in.now_ns - 20 * kMs;
  in.safety_level = kLevelOk;
  return in;
}

void expect_off(const WatchdogOutput& out, uint32_t trip) {
  EXPECT_FALSE(out.motor_on);
  EXPECT_EQ(out.torque_ref_nm, 0.0);
  EXPECT_NE(out.trips & trip, 0u) << "trips " << out.trips << " lack " << trip;
}

std::string describe(uint32_t trips) {
  char buf[128];
  return describe_trips(trips, buf, sizeof buf);
}

const WatchdogParams kParams{};  // 5 ms command, 200 ms supervisor, 80 Nm

TEST(watchdog, DefaultsAreTheDocumentedOnes) {
  EXPECT_EQ(kParams.command_timeout_ns, 5 * kMs);
  EXPECT_EQ(kParams.supervisor_timeout_ns, 200 * kMs);
  EXPECT_EQ(kParams.max_torque_nm, 80.0);
  EXPECT_TRUE(kParams.require_supervisor);
}

TEST(watchdog, NoCommandEverIsOff) {
  WatchdogInput in = healthy();
  in.have_command = false;
  const auto out = evaluate(kParams, in);
  expect_off(out, kTripNoCommand);
  EXPECT_EQ(out.trips, uint32_t{kTripNoCommand});
}

TEST(watchdog, FreshValidCommandIsOnWithItsTorque) {
  const auto out = evaluate(kParams, healthy());
  EXPECT_TRUE(out.motor_on);
  EXPECT_EQ(out.torque_ref_nm, 12.5);
  EXPECT_EQ(out.trips, uint32_t{kTripNone});

  WatchdogInput neg = healthy();
  neg.torque_ref_nm = -80.0;  // exactly the limit, extension direction
  const auto o2 = evaluate(kParams, neg);
  EXPECT_TRUE(o2.motor_on);
  EXPECT_EQ(o2.torque_ref_nm, -80.0);
}

TEST(watchdog, WarningLevelPassesTheCommandThrough) {
  WatchdogInput in = healthy();
  in.safety_level = kLevelWarning;
  const auto out = evaluate(kParams, in);
  EXPECT_TRUE(out.motor_on);
  EXPECT_EQ(out.torque_ref_nm, 12.5);
  EXPECT_EQ(out.trips, uint32_t{kTripNone});
}

TEST(watchdog, CommandExactlyAtTimeoutIsStillValidOneNanosecondBeyondIsOff) {
  WatchdogInput in = healthy();
  in.command_arrival_ns = in.now_ns - kParams.command_timeout_ns;  // age == timeout: inclusive
  EXPECT_TRUE(evaluate(kParams, in).motor_on);
  in.command_arrival_ns -= 1;  // age == timeout + 1 ns
  const auto out = evaluate(kParams, in);
  expect_off(out, kTripNoCommand);
  EXPECT_EQ(out.trips, uint32_t{kTripNoCommand});
}

TEST(watchdog, NonFiniteTorqueIsInvalid) {
  for (double t : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                   -std::numeric_limits<double>::infinity()}) {
    WatchdogInput in = healthy();
    in.torque_ref_nm = t;
    const auto out = evaluate(kParams, in);
    expect_off(out, kTripCommandInvalid);
    EXPECT_EQ(out.trips, uint32_t{kTripCommandInvalid}) << t;
    EXPECT_FALSE(std::isnan(out.torque_ref_nm));
  }
}

TEST(watchdog, TorqueAboveMaxIsInvalid) {
  WatchdogInput in = healthy();
  in.torque_ref_nm = std::nextafter(80.0, 100.0);
  expect_off(evaluate(kParams, in), kTripCommandInvalid);
  in.torque_ref_nm = -80.5;
  expect_off(evaluate(kParams, in), kTripCommandInvalid);
  WatchdogParams p = kParams;
  p.max_torque_nm = 10.0;
  in.torque_ref_nm = 12.5;  // fine at 80, not at 10
  expect_off(evaluate(p, in), kTripCommandInvalid);
}

TEST(watchdog, UnknownMotorModeIsInvalid) {
  for (uint8_t mode : {uint8_t{2}, uint8_t{7}, uint8_t{255}}) {
    WatchdogInput in = healthy();
    in.motor_mode = mode;
    const auto out = evaluate(kParams, in);
    expect_off(out, kTripCommandInvalid);
    EXPECT_EQ(out.trips, uint32_t{kTripCommandInvalid}) << int{mode};
  }
}

TEST(watchdog, InvalidTorqueWithMotorOffIsStillReportedInvalid) {
  WatchdogInput in = healthy();
  in.motor_mode = kMotorOff;
  in.torque_ref_nm = std::numeric_limits<double>::quiet_NaN();
  const auto out = evaluate(kParams, in);
  expect_off(out, kTripCommandInvalid);
  EXPECT_EQ(out.trips & kTripCommandedOff, 0u);
}

TEST(watchdog, MotorModeOffIsCommandedOff) {
  WatchdogInput in = healthy();
  in.motor_mode = kMotorOff;
  const auto out = evaluate(kParams, in);
  expect_off(out, kTripCommandedOff);
  EXPECT_EQ(out.trips, uint32_t{kTripCommandedOff});
}

TEST(watchdog, SafetyEStopIsOffWhateverTheCommand) {
  WatchdogInput in = healthy();
  in.safety_level = kLevelEStop;
  auto out = evaluate(kParams, in);
  expect_off(out, kTripEStop);
  EXPECT_EQ(out.trips, uint32_t{kTripEStop});
  in.safety_level = 9;  // anything above e-stop is e-stop
  expect_off(evaluate(kParams, in), kTripEStop);
}

TEST(watchdog, ControlledStopKeepsMotorOnAtZeroTorque) {
  WatchdogInput in = healthy();
  in.safety_level = kLevelControlledStop;
  const auto out = evaluate(kParams, in);
  EXPECT_TRUE(out.motor_on);
  EXPECT_EQ(out.torque_ref_nm, 0.0);
  EXPECT_EQ(out.trips, uint32_t{kTripControlledStop});
}

TEST(watchdog, ControlledStopWithoutValidCommandIsOff) {
  WatchdogInput in = healthy();
  in.safety_level = kLevelControlledStop;
  in.have_command = false;
  const auto out = evaluate(kParams, in);
  expect_off(out, kTripNoCommand);
  EXPECT_NE(out.trips & kTripControlledStop, 0u);
}

TEST(watchdog, NoSafetyStateIsOnDuringGracePeriodOffAfterSupervisorTimeout) {
  WatchdogInput in = healthy();
  in.have_safety_state = false;
  in.safety_level = kLevelEStop;  // ignored without a state
  in.started_ns = in.now_ns - 10 * kMs;
  auto out = evaluate(kParams, in);
  EXPECT_TRUE(out.motor_on);
  EXPECT_EQ(out.torque_ref_nm, 12.5);
  EXPECT_EQ(out.trips, uint32_t{kTripNone});

  in.started_ns = in.now_ns - kParams.supervisor_timeout_ns;  // exactly the timeout: still on
  EXPECT_TRUE(evaluate(kParams, in).motor_on);
  in.started_ns -= 1;
  out = evaluate(kParams, in);
  expect_off(out, kTripSupervisorLost);
  EXPECT_EQ(out.trips, uint32_t{kTripSupervisorLost});
}

TEST(watchdog, StaleSafetyStateIsOff) {
  WatchdogInput in = healthy();
  in.safety_arrival_ns = in.now_ns - kParams.supervisor_timeout_ns;
  EXPECT_TRUE(evaluate(kParams, in).motor_on);
  in.safety_arrival_ns -= 1;
  const auto out = evaluate(kParams, in);
  expect_off(out, kTripSupervisorLost);
  EXPECT_EQ(out.trips, uint32_t{kTripSupervisorLost});
  // A recent start does not excuse a stale state once one was received.
  in.started_ns = in.now_ns;
  expect_off(evaluate(kParams, in), kTripSupervisorLost);
}

TEST(watchdog, RequireSupervisorFalseIgnoresMissingOrStaleState) {
  WatchdogParams p = kParams;
  p.require_supervisor = false;
  WatchdogInput in = healthy();
  in.have_safety_state = false;
  in.started_ns = in.now_ns - 10'000 * kMs;
  auto out = evaluate(p, in);
  EXPECT_TRUE(out.motor_on);
  EXPECT_EQ(out.trips, uint32_t{kTripNone});
  in.have_safety_state = true;
  in.safety_arrival_ns = in.now_ns - 10'000 * kMs;
  out = evaluate(p, in);
  EXPECT_TRUE(out.motor_on);
  EXPECT_EQ(out.torque_ref_nm, 12.5);
  // An e-stop it did receive still counts.
  in.safety_level = kLevelEStop;
  expect_off(evaluate(p, in), kTripEStop);
}

TEST(watchdog, SeveralTripsAreAllReported) {
  WatchdogInput in = healthy();
  in.have_command = false;
  in.safety_level = kLevelEStop;
  in.safety_arrival_ns = in.now_ns - 1'000 * kMs;
  const auto out = evaluate(kParams, in);
  EXPECT_FALSE(out.motor_on);
  EXPECT_EQ(out.trips, uint32_t{kTripNoCommand | kTripEStop | kTripSupervisorLost});
}

TEST(watchdog, DescribeTripsNamesEachFlag) {
  EXPECT_EQ(describe(kTripNone), "none");
  EXPECT_EQ(describe(kTripNoCommand), "no-command");
  EXPECT_EQ(describe(kTripCommandInvalid), "command-invalid");
  EXPECT_EQ(describe(kTripEStop), "e-stop");
  EXPECT_EQ(describe(kTripControlledStop), "controlled-stop");
  EXPECT_EQ(describe(kTripSupervisorLost), "supervisor-lost");
  EXPECT_EQ(describe(kTripCommandedOff), "commanded-off");
  EXPECT_EQ(describe(kTripNoCommand | kTripEStop | kTripSupervisorLost),
            "no-command+e-stop+supervisor-lost");
  EXPECT_EQ(describe(0x3F),
            "no-command+command-invalid+e-stop+controlled-stop+supervisor-lost+commanded-off");
  EXPECT_EQ(describe(1u << 12), "none");  // unknown bits are not named
}

TEST(watchdog, DescribeTripsStaysWithinASmallBuffer) {
  char buf[16];
  std::memset(buf, 'X', sizeof buf);
  const char* s = describe_trips(kTripNoCommand | kTripSupervisorLost, buf, 12);
  EXPECT_EQ(s, buf);
  EXPECT_LT(std::strlen(buf), 12u);
  EXPECT_EQ(std::string(buf).rfind("no-command", 0), 0u) << buf;
  EXPECT_EQ(buf[12], 'X');  // nothing written past size
  char none[1] = {'Y'};
  describe_trips(kTripEStop, none, 0);  // size 0: untouched
  EXPECT_EQ(none[0], 'Y');
}

TEST(watchdog, DescribeTripsNeverSaysNoneWhenATripIsSet) {
  // A name that does not fit is truncated, never replaced by "none".
  char buf[8];
  EXPECT_STRNE(describe_trips(kTripCommandInvalid, buf, sizeof buf), "none");
}

// The device loop at 1 kHz: commands arrive every millisecond until t_last, then stop. The torque
// must be off within command_timeout + 1 ms of the last command, and on until the timeout.
TEST(watchdog, TorqueOffWithinCommandTimeoutPlusOneMillisecondAtOneKilohertz) {
  const WatchdogParams p{};
  WatchdogInput in;
  in.started_ns = 0;
  in.have_safety_state = true;
  in.safety_level = kLevelOk;
  const int64_t last_command_ns = 500 * kMs + 300'000;  // commands are not tick-aligned
  int64_t off_at = -1;
  for (int64_t tick = 0; tick <= 600; ++tick) {
    in.now_ns = tick * kMs;
    in.safety_arrival_ns = in.now_ns - (tick % 10) * kMs;  // 100 Hz heartbeat
    // Commands arrive 0.3 ms after each tick, up to last_command_ns.
    const int64_t arrival = in.now_ns - 700'000;
    if (tick >= 1 && arrival <= last_command_ns) {
      in.have_command = true;
      in.command_arrival_ns = arrival;
      in.motor_mode = kMotorTorque;
      in.torque_ref_nm = 20.0;
    }
    const auto out = evaluate(p, in);
    if (tick >= 1 && in.now_ns <= last_command_ns + p.command_timeout_ns) {
      EXPECT_TRUE(out.motor_on) << "tick " << tick;
      EXPECT_EQ(out.torque_ref_nm, 20.0) << "tick " << tick;
    }
    if (!out.motor_on && tick >= 1 && off_at < 0) off_at = in.now_ns;
    if (off_at >= 0) {
      EXPECT_FALSE(out.motor_on) << "back on at tick " << tick;
      EXPECT_NE(out.trips & kTripNoCommand, 0u);
    }
  }
  ASSERT_GE(off_at, 0) << "torque never went off";
  EXPECT_GT(off_at, last_command_ns + p.command_timeout_ns);
  EXPECT_LE(off_at, last_command_ns + p.command_timeout_ns + 1 * kMs);
}

}  // namespace
}  // namespace exo::device
