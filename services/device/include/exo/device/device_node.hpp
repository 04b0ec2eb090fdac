// The DDS side of an exoskeleton device, the same for the simulator and a hardware gateway
// (after ros2_control's hardware_interface: the services above cannot tell which one runs).
// It is the clock of the loop: one sensor sample set per millisecond (or per command in
// lock-step), the commands applied through the actuator-side watchdog, and the run's loop
// statistics for the report.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "exo.h"
#include "exo/device/watchdog.hpp"
#include "exo/runtime/service.hpp"

namespace exo::device {

struct Command {
  bool motor_on = false;
  double torque_ref_nm = 0.0;
  // The stiffness planner's newest set point (variable-stiffness actuators), if one arrived
  // within the node's stiffness_timeout; without it the stiffness motor holds still.
  bool have_stiffness = false;
  exo_StiffnessSetpoint stiffness{};
};

class Device {
 public:
  virtual ~Device() = default;
  // Applies `command` for one cycle and fills the sensor samples of the cycle's end. The node
  // sets the sequence numbers and time stamps.
  virtual void cycle(const Command& command, exo_JointState& joint, exo_EmgFrame& emg) noexcept = 0;
  // A paced device (a hardware gateway) is the loop's clock itself: the node then calls
  // wait_cycle() instead of sleeping to its own 1 ms timer. wait_cycle() blocks until the
  // device's next sample is there; false (timeout, closed or failed device) ends the loop.
  virtual bool paced() const { return false; }
  virtual bool wait_cycle(int64_t /*timeout_ns*/) noexcept { return true; }
  // A device with a natural end (a replayed recording) returns true once it has no more
  // samples; the loop then ends as if the device had stopped.
  virtual bool finished() const noexcept { return false; }
  // Lock-step only: the EMG of the next cycle, made before that cycle's command, by a device
  // whose EMG does not depend on the command (the simulator: its wearer acts on the state at the
  // start of a step). The node publishes it at once, so the estimate is made while the
  // controller answers the current sample, and does not publish the next cycle's EMG again;
  // cycle() must then give the same frame. False: no such frame (the node publishes each EMG
  // with its cycle).
  virtual bool next_emg(exo_EmgFrame& /*emg*/) noexcept { return false; }
};

struct DeviceNodeOptions {
  bool lockstep = false;
  int64_t lockstep_timeout_ns = 100'000'000;
  int64_t period_ns = 1'000'000;
  int64_t paced_timeout_ns = 100'000'000;  // paced device: no sample for this long ends the loop
  int64_t stiffness_timeout_ns = 20'000'000;  // an older stiffness set point is not applied
  double duration_s = 0.0;  // 0 = until stopped
  WatchdogParams watchdog;
};

// The parameters every device service shares: command_timeout_ms, supervisor_timeout_ms,
// require_supervisor, duration_s, and, where the device can run in lock-step, mode
// (realtime | lockstep) and lockstep_timeout_ms. Their names, for parse_params' list of known
// keys, and their values from the parsed key=value map (errors named per key).
std::vector<std::string> node_param_names(bool lockstep_capable);
void node_options_from_params(const std::map<std::string, std::string>& kv, bool lockstep_capable,
                              DeviceNodeOptions& options, std::vector<std::string>& errors);

// Runs the loop until a stop is requested (or the duration elapsed); returns the statistics
// for the run report.
nlohmann::json run_device_node(rt::Service& service, Device& device, const DeviceNodeOptions& options);

}  // namespace exo::device
