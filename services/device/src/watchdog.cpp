#include "exo/device/watchdog.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>

namespace exo::device {

namespace {
constexpr uint8_t kMotorOff = 0, kMotorTorque = 1;
constexpr uint8_t kLevelControlledStop = 2, kLevelEStop = 3;
}  // namespace

WatchdogOutput evaluate(const WatchdogParams& p, const WatchdogInput& in) noexcept {
  WatchdogOutput out;
  if (!in.have_command || in.now_ns - in.command_arrival_ns > p.command_timeout_ns)
    out.trips |= kTripNoCommand;
  else if ((in.motor_mode != kMotorOff && in.motor_mode != kMotorTorque) ||
           !std::isfinite(in.torque_ref_nm) || std::fabs(in.torque_ref_nm) > p.max_torque_nm)
    out.trips |= kTripCommandInvalid;
  else if (in.motor_mode == kMotorOff)
    out.trips |= kTripCommandedOff;

  if (p.require_supervisor) {
    const int64_t since = in.have_safety_state ? in.safety_arrival_ns : in.started_ns;
    if (in.now_ns - since > p.supervisor_timeout_ns) out.trips |= kTripSupervisorLost;
  }
  if (in.have_safety_state && in.safety_level >= kLevelEStop) out.trips |= kTripEStop;
  else if (in.have_safety_state && in.safety_level == kLevelControlledStop)
    out.trips |= kTripControlledStop;

  constexpr uint32_t kOff = kTripNoCommand | kTripCommandInvalid | kTripEStop |
                            kTripSupervisorLost | kTripCommandedOff;
  if (out.trips & kOff) return out;  // motor off, zero torque
  out.motor_on = true;
  out.torque_ref_nm = (out.trips & kTripControlledStop) ? 0.0 : in.torque_ref_nm;
  return out;
}

const char* describe_trips(uint32_t trips, char* buf, unsigned size) noexcept {
  static constexpr const char* kNames[] = {"no-command",      "command-invalid", "e-stop",
                                           "controlled-stop", "supervisor-lost", "commanded-off"};
  if (size == 0) return buf;
  trips &= (1u << 6) - 1;  // bits without a name are not trips
  if (trips == 0) {
    std::snprintf(buf, size, "none");
    return buf;
  }
  buf[0] = '\0';
  size_t used = 0;
  for (unsigned i = 0; i < 6 && used + 1 < size; ++i) {
    if (!(trips & (1u << i))) continue;
    // snprintf truncates what does not fit: a short buffer shows the start, never "none".
    const int n = std::snprintf(buf + used, size - used, "%s%s", used ? "+" : "", kNames[i]);
    if (n < 0) break;
    used += static_cast<size_t>(n);
  }
  return buf;
}

}  // namespace exo::device
