// ControllerParams from key/value configuration (start-up only; may allocate and reports errors).
#include <cmath>
#include <functional>

#include "exo/common/parse_number.hpp"

#include "exo/control/controller.hpp"

namespace exo::control {

using exo::parse_number;
using exo::trim;

std::optional<ControllerParams> params_from_config(const std::map<std::string, std::string>& kv,
                                                   std::vector<std::string>& errors) {
  const std::size_t errors_before = errors.size();
  ControllerParams p;

  struct Number {
    double* target;
    double scale;  // value in config units * scale = value in SI
  };
  const std::map<std::string, Number, std::less<>> numbers{
      {"mass", {&p.admittance.mass, 1.0}},
      {"damping", {&p.admittance.damping, 1.0}},
      {"stiffness", {&p.admittance.stiffness, 1.0}},
      {"equilibrium_deg", {&p.admittance.equilibrium_rad, kDegToRad}},
      {"kp", {&p.kp_nm_per_rad, 1.0}},
      {"kd", {&p.kd_nm_s_per_rad, 1.0}},
      {"max_torque_nm", {&p.max_torque_nm, 1.0}},
      {"dt_s", {&p.dt_s, 1.0}},
      {"rom_min_deg", {&p.rom_min_rad, kDegToRad}},
      {"rom_max_deg", {&p.rom_max_rad, kDegToRad}},
      {"gravity_moment_nm", {&p.gravity_moment_nm, 1.0}},
      {"thigh_angle_deg", {&p.thigh_angle_rad, kDegToRad}},
  };

  for (const auto& [key, raw] : kv) {
    const std::string_view value = trim(raw);
    if (key == "mode") {
      if (value == "off") {
        p.default_mode = Mode::Off;
      } else if (value == "transparent") {
        p.default_mode = Mode::Transparent;
      } else if (value == "admittance") {
        p.default_mode = Mode::Admittance;
      } else {
        errors.push_back("mode: expected off, transparent or admittance, got '" + raw + "'");
      }
    } else if (key == "reference_form") {
      if (value == "absolute") {
        p.admittance.form = ReferenceForm::Absolute;
      } else if (value == "offset") {
        p.admittance.form = ReferenceForm::OffsetFromMeasured;
      } else {
        errors.push_back("reference_form: expected absolute or offset, got '" + raw + "'");
      }
    } else if (key == "gravity_ff") {
      if (value == "true" || value == "1") {
        p.gravity_ff = true;
      } else if (value == "false" || value == "0") {
        p.gravity_ff = false;
      } else {
        errors.push_back("gravity_ff: expected true or false, got '" + raw + "'");
      }
    } else if (const auto it = numbers.find(key); it != numbers.end()) {
      if (const auto v = parse_number(value)) {
        *it->second.target = *v * it->second.scale;
      } else {
        errors.push_back(key + ": expected a finite number, got '" + raw + "'");
      }
    } else {
      errors.push_back("unknown key '" + key + "'");
    }
  }

  for (auto& e : p.validate()) errors.push_back(std::move(e));
  if (errors.size() != errors_before) return std::nullopt;
  return p;
}

}  // namespace exo::control
