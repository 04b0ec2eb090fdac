#include "sim_config.hpp"

#include <cmath>

#include "exo/common/parse_number.hpp"

#include "exo/runtime/service.hpp"

namespace exo::simcfg {
using exo::number_param;

std::optional<SimConfig> from_params(const std::vector<std::string>& params,
                                     std::vector<std::string>& errors) {
  std::vector<std::string> known = {"speed_kmh", "body_mass_kg", "height_m", "seed", "emg_noise_mv",
                                     "emg_amplitude_mv", "inject_fault", "inject_at_s", "actuator",
                                     "initial_stiffness_nm_per_rad", "subject", "scenario",
                                     "calibration_cycle_s", "calibration_trials_per_level", "calibration_mvc",
                                     "stand_up_repetitions", "stand_up_duration_s", "stop_after_s", "exoskeleton",
                                     "electromechanical_delay_ms", "exo_shank_mass_kg", "exo_shank_com_m",
                                     "exo_shank_inertia_kg_m2"};
  for (auto& n : device::node_param_names(true)) known.push_back(n);
  const size_t before = errors.size();
  auto kv = rt::parse_params(params, known, errors);
  SimConfig c;
  double v = 0;
  device::node_options_from_params(kv, true, c.node, errors);
  // A simulated subject sets body and muscles first; body_mass_kg / height_m still override.
  if (auto it = kv.find("subject"); it != kv.end() && it->second != "default") {
    if (auto subject = sim::simulated_subject(it->second)) {
      c.subject = subject->id;
      c.plant.subject = subject->body;
      c.plant.muscles = subject->muscles;
      c.plant.emg.amplitude_mv = subject->emg_amplitude_mv;
    } else {
      std::string ids;
      for (const auto& id : sim::simulated_subject_ids()) ids += (ids.empty() ? "" : ", ") + id;
      errors.push_back("parameter subject='" + it->second + "': expected default or one of " + ids);
    }
  }
  if (auto it = kv.find("scenario"); it != kv.end() && it->second != "walk") {
    if (it->second == "calibration") {
      sim::CalibrationProtocolParams cal;
      if (number_param(kv, "calibration_cycle_s", 1.0, 120.0, v, errors)) cal.cycle_s = v;
      if (number_param(kv, "calibration_trials_per_level", 1, 20, v, errors)) cal.trials_per_level = static_cast<int>(v);
      if (number_param(kv, "calibration_mvc", 0, 1, v, errors)) cal.mvc = v != 0.0;
      for (const auto& e : cal.validate()) errors.push_back("calibration protocol: " + e);
      if (!c.plant.muscles && !kv.count("subject"))
        errors.push_back("parameter scenario=calibration: needs a simulated subject (subject=" +
                         sim::simulated_subject_ids().front() + " ...): the protocol measures their muscles");
      c.calibration = cal;
    } else if (it->second == "stand-up") {
      sim::StandUpParams up;
      if (number_param(kv, "stand_up_repetitions", 1, 1000, v, errors)) {
        if (v == std::floor(v))
          up.repetitions = static_cast<int>(v);
        else
          errors.push_back("parameter stand_up_repetitions=" + kv["stand_up_repetitions"] +
                           ": expected a whole number");
      }
      // Each rise and each sit-down.
      if (number_param(kv, "stand_up_duration_s", 0.5, 60.0, v, errors)) up.motion_s = v;
      c.stand_up = up;  // validated below, once the body is known
    } else {
      errors.push_back("parameter scenario='" + it->second +
                       "': expected walk, calibration or stand-up");
    }
  }
  const std::string scenario = kv.count("scenario") ? kv["scenario"] : "walk";
  if (scenario != "calibration")
    for (const char* k : {"calibration_cycle_s", "calibration_trials_per_level", "calibration_mvc"})
      if (kv.count(k)) errors.push_back(std::string("parameter ") + k + ": only with scenario=calibration");
  if (scenario != "stand-up")
    for (const char* k : {"stand_up_repetitions", "stand_up_duration_s"})
      if (kv.count(k))
        errors.push_back(std::string("parameter ") + k + ": only with scenario=stand-up");
  if (number_param(kv, "speed_kmh", 0.1, 6.0, v, errors)) c.plant.gait.speed_kmh = v;
  // Another exoskeleton's shank-side link than Vantilt's (a lighter Bowden-driven one, say).
  if (number_param(kv, "exo_shank_mass_kg", 0, 20, v, errors)) c.plant.exo_segment.mass_kg = v;
  if (number_param(kv, "exo_shank_com_m", 0, 0.6, v, errors)) c.plant.exo_segment.com_from_knee_m = v;
  if (number_param(kv, "exo_shank_inertia_kg_m2", 0, 1, v, errors)) c.plant.exo_segment.inertia_com_kg_m2 = v;
  if (auto it = kv.find("exoskeleton"); it != kv.end()) {
    if (it->second == "removed") {
      // Zhu's baseline: the wearer walks without it, whatever its link (so an experiment's
      // conditions can share one set of exo_shank_* parameters with its baseline).
      c.plant.exoskeleton_worn = false;
      c.plant.exo_segment = {0.0, 0.0, 0.0};
    } else if (it->second != "worn") {
      errors.push_back("parameter exoskeleton='" + it->second + "': expected worn or removed");
    }
  }
  // Simulated seconds, so a lock-step run covers the same samples however fast the host is.
  if (number_param(kv, "stop_after_s", 0.001, 1e7, v, errors)) c.stop_after_s = v;
  if (number_param(kv, "body_mass_kg", 30, 200, v, errors)) c.plant.subject.body_mass_kg = v;
  if (number_param(kv, "height_m", 1.2, 2.2, v, errors)) c.plant.subject.height_m = v;
  if (number_param(kv, "seed", 0, 1e15, v, errors)) c.plant.emg.seed = static_cast<uint64_t>(v);
  if (number_param(kv, "emg_noise_mv", 0, 10, v, errors)) c.plant.emg.sensor_noise_mv = v;
  // How long the EMG leads the wearer's torque in walking (0 = simultaneous).
  if (number_param(kv, "electromechanical_delay_ms", 0, 200, v, errors))
    c.plant.wearer.electromechanical_delay_s = v / 1000.0;
  if (number_param(kv, "emg_amplitude_mv", 0, 100, v, errors))
    c.plant.emg.amplitude_mv.fill(v);
  if (auto it = kv.find("inject_fault"); it != kv.end()) {
    const std::string& f = it->second;
    if (f == "nan-angle") c.fault.kind = FaultKind::NanAngle;
    else if (f == "inf-velocity") c.fault.kind = FaultKind::InfVelocity;
    else if (f == "angle-out-of-range") c.fault.kind = FaultKind::AngleOutOfRange;
    else if (f == "nan-emg") c.fault.kind = FaultKind::NanEmg;
    else errors.push_back("parameter inject_fault='" + f + "': expected nan-angle, inf-velocity, angle-out-of-range or nan-emg");
    double at = 2.0;
    number_param(kv, "inject_at_s", 0.001, 1e6, at, errors);
    c.fault.cycle = static_cast<uint64_t>(std::llround(at / c.plant.dt_s));
  }
  // The actuator: the SEA (default) or a variable-stiffness one of exo::actuators, its mechanism
  // starting where it gives initial_stiffness_nm_per_rad (default: its softest) at rest.
  if (auto it = kv.find("actuator"); it != kv.end() && it->second != "sea") {
    if (const auto kind = actuators::parse_actuator(it->second)) {
      sim::VsaParams vsa;
      vsa.actuator = actuators::default_params(*kind);
      if (number_param(kv, "initial_stiffness_nm_per_rad", 0, 1e5, v, errors)) {
        const actuators::Actuator a(vsa.actuator);
        const auto range = a.stiffness_range();
        if (v < range.min_nm_per_rad || v > range.max_nm_per_rad)
          errors.push_back("parameter initial_stiffness_nm_per_rad=" + kv["initial_stiffness_nm_per_rad"] + ": " +
                           it->second + " gives " + std::to_string(range.min_nm_per_rad) + " to " +
                           std::to_string(range.max_nm_per_rad) + " N m/rad");
        else
          vsa.initial_setpoint = a.setpoint_for_stiffness(v).setpoint;
      }
      c.plant.vsa = vsa;
    } else {
      errors.push_back("parameter actuator='" + it->second + "': expected sea, " + actuators::actuator_names_list());
    }
  } else if (kv.count("initial_stiffness_nm_per_rad")) {
    errors.push_back("parameter initial_stiffness_nm_per_rad: only for a variable-stiffness actuator (actuator=" +
                     actuators::actuator_names_list() + ")");
  }
  if (c.stand_up) {
    // The weight the knee carries is the plant's body's (a subject's, or body_mass_kg/height_m);
    // the co-contraction at rest is the plant's, so the level is continuous at each motion's ends.
    c.stand_up->subject = c.plant.subject;
    c.stand_up->baseline_co_contraction = c.plant.emg.co_contraction;
    for (const auto& e : c.stand_up->validate()) errors.push_back("stand-up protocol: " + e);
  }
  for (const auto& e : sim::validate(c.plant)) errors.push_back("plant: " + e);
  if (errors.size() != before) return std::nullopt;
  return c;
}

}  // namespace exo::simcfg
