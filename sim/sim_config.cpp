#include "sim_config.hpp"

#include <cmath>

#include "exo/common/parse_number.hpp"

#include "exo/runtime/service.hpp"

namespace exo::simcfg {
using exo::parse_number;

namespace {

bool number(const std::string& key, const std::string& text, double lo, double hi, double& out,
            std::vector<std::string>& errors) {
  const auto parsed = parse_number(text);
  if (!parsed) {
    errors.push_back("parameter " + key + "='" + text + "': not a number");
    return false;
  }
  const double v = *parsed;
  if (v < lo || v > hi) {
    errors.push_back("parameter " + key + "=" + text + ": out of range [" + std::to_string(lo) +
                     ", " + std::to_string(hi) + "]");
    return false;
  }
  out = v;
  return true;
}

}  // namespace

std::optional<SimConfig> from_params(const std::vector<std::string>& params,
                                     std::vector<std::string>& errors) {
  const std::vector<std::string> known = {
      "mode", "speed_kmh", "body_mass_kg", "height_m", "seed", "emg_noise_mv", "emg_amplitude_mv",
      "command_timeout_ms", "supervisor_timeout_ms", "require_supervisor", "lockstep_timeout_ms",
      "duration_s", "inject_fault", "inject_at_s"};
  const size_t before = errors.size();
  auto kv = rt::parse_params(params, known, errors);
  SimConfig c;
  double v = 0;
  if (auto it = kv.find("mode"); it != kv.end()) {
    if (it->second == "lockstep") c.node.lockstep = true;
    else if (it->second != "realtime")
      errors.push_back("parameter mode='" + it->second + "': expected realtime or lockstep");
  }
  if (kv.count("speed_kmh") && number("speed_kmh", kv["speed_kmh"], 0.1, 6.0, v, errors)) c.plant.gait.speed_kmh = v;
  if (kv.count("body_mass_kg") && number("body_mass_kg", kv["body_mass_kg"], 30, 200, v, errors)) c.plant.subject.body_mass_kg = v;
  if (kv.count("height_m") && number("height_m", kv["height_m"], 1.2, 2.2, v, errors)) c.plant.subject.height_m = v;
  if (kv.count("seed") && number("seed", kv["seed"], 0, 1e15, v, errors)) c.plant.emg.seed = static_cast<uint64_t>(v);
  if (kv.count("emg_noise_mv") && number("emg_noise_mv", kv["emg_noise_mv"], 0, 10, v, errors)) c.plant.emg.sensor_noise_mv = v;
  if (kv.count("emg_amplitude_mv") && number("emg_amplitude_mv", kv["emg_amplitude_mv"], 0, 100, v, errors))
    c.plant.emg.amplitude_mv.fill(v);
  if (kv.count("command_timeout_ms") && number("command_timeout_ms", kv["command_timeout_ms"], 1, 1000, v, errors))
    c.node.watchdog.command_timeout_ns = static_cast<int64_t>(v * 1e6);
  if (kv.count("supervisor_timeout_ms") && number("supervisor_timeout_ms", kv["supervisor_timeout_ms"], 10, 10000, v, errors))
    c.node.watchdog.supervisor_timeout_ns = static_cast<int64_t>(v * 1e6);
  if (auto it = kv.find("require_supervisor"); it != kv.end()) {
    if (it->second == "true") c.node.watchdog.require_supervisor = true;
    else if (it->second == "false") c.node.watchdog.require_supervisor = false;
    else errors.push_back("parameter require_supervisor='" + it->second + "': expected true or false");
  }
  if (kv.count("lockstep_timeout_ms") && number("lockstep_timeout_ms", kv["lockstep_timeout_ms"], 1, 10000, v, errors))
    c.node.lockstep_timeout_ns = static_cast<int64_t>(v * 1e6);
  if (kv.count("duration_s") && number("duration_s", kv["duration_s"], 0, 1e6, v, errors)) c.node.duration_s = v;
  if (auto it = kv.find("inject_fault"); it != kv.end()) {
    const std::string& f = it->second;
    if (f == "nan-angle") c.fault.kind = FaultKind::NanAngle;
    else if (f == "inf-velocity") c.fault.kind = FaultKind::InfVelocity;
    else if (f == "angle-out-of-range") c.fault.kind = FaultKind::AngleOutOfRange;
    else if (f == "nan-emg") c.fault.kind = FaultKind::NanEmg;
    else errors.push_back("parameter inject_fault='" + f + "': expected nan-angle, inf-velocity, angle-out-of-range or nan-emg");
    double at = 2.0;
    if (kv.count("inject_at_s")) number("inject_at_s", kv["inject_at_s"], 0.001, 1e6, at, errors);
    c.fault.cycle = static_cast<uint64_t>(std::llround(at / c.plant.dt_s));
  }
  for (const auto& e : sim::validate(c.plant)) errors.push_back("plant: " + e);
  if (errors.size() != before) return std::nullopt;
  return c;
}

}  // namespace exo::simcfg
