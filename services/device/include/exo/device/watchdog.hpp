// The actuator side's own safety layer (DESIGN.md, "Safety, in two independent layers"): whatever
// device runs (simulator or gateway), no valid command in time, an e-stop, or a lost supervisor
// puts the motor torque off (backdrivable), decided here without any other process.
// Pure: time is passed in, nothing is read or allocated.
#pragma once

#include <cstdint>

namespace exo::device {

struct WatchdogParams {
  int64_t command_timeout_ns = 5'000'000;      // no valid command for this long: torque off
  int64_t supervisor_timeout_ns = 200'000'000;  // no safety state for this long: torque off
  double max_torque_nm = 80.0;                  // |torque_ref| above this is an invalid command
  bool require_supervisor = true;
};

enum TripFlags : uint32_t {
  kTripNone = 0,
  kTripNoCommand = 1u << 0,        // never received or timed out
  kTripCommandInvalid = 1u << 1,   // non-finite or out-of-range torque, unknown motor mode
  kTripEStop = 1u << 2,            // the supervisor's state is e-stop
  kTripControlledStop = 1u << 3,   // controlled stop: motor on, torque reference 0
  kTripSupervisorLost = 1u << 4,   // no safety state in time
  kTripCommandedOff = 1u << 5,     // the controller asked for torque off
};

struct WatchdogInput {
  int64_t now_ns = 0;
  bool have_command = false;
  int64_t command_arrival_ns = 0;
  uint8_t motor_mode = 0;  // exo_kMotorOff / exo_kMotorTorque
  double torque_ref_nm = 0.0;
  bool have_safety_state = false;
  int64_t safety_arrival_ns = 0;
  uint8_t safety_level = 0;  // exo_kLevel*
  int64_t started_ns = 0;    // when the loop started: the grace period for a first safety state
};

struct WatchdogOutput {
  bool motor_on = false;
  double torque_ref_nm = 0.0;
  uint32_t trips = kTripNone;  // why the torque is not what was commanded (0 = as commanded)
};

// Torque off for anything but a fresh, valid command under a live supervisor in a level below
// controlled stop. Controlled stop keeps the motor on at zero torque (the wearer is held
// transparently, not dropped); e-stop turns it off.
WatchdogOutput evaluate(const WatchdogParams& params, const WatchdogInput& in) noexcept;

// Names of the set trip flags, "+"-separated, into buf; returns buf.
const char* describe_trips(uint32_t trips, char* buf, unsigned size) noexcept;

}  // namespace exo::device
