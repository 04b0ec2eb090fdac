// Admittance (Chen eq. 21, exact ZOH discretisation) and joint position loop.
#include "exo/control/controller.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <unsupported/Eigen/MatrixFunctions>

namespace exo::control {

namespace {

bool finite_positive(double v) {
  return std::isfinite(v) && v > 0.0;
}

bool mode_known(Mode m) {
  return m == Mode::Off || m == Mode::Transparent || m == Mode::Admittance;
}

}  // namespace

std::vector<std::string> AdmittanceParams::validate() const {
  std::vector<std::string> e;
  if (!finite_positive(mass)) e.push_back("admittance mass M_d must be finite and > 0 kg m^2");
  if (!finite_positive(damping))
    e.push_back("admittance damping C_d must be finite and > 0 N m s/rad");
  if (!finite_positive(stiffness))
    e.push_back("admittance stiffness K_d must be finite and > 0 N m/rad");
  if (!std::isfinite(equilibrium_rad)) e.push_back("admittance equilibrium must be finite");
  if (form != ReferenceForm::Absolute && form != ReferenceForm::OffsetFromMeasured) {
    e.push_back("admittance reference form is unknown");
  }
  if (form == ReferenceForm::OffsetFromMeasured && equilibrium_rad != 0.0) {
    e.push_back(
        "admittance equilibrium must be 0 with reference_form=offset (Chen eq. 21: q~ -> 0)");
  }
  return e;
}

std::vector<std::string> ControllerParams::validate() const {
  std::vector<std::string> e = admittance.validate();
  if (!(std::isfinite(kp_nm_per_rad) && kp_nm_per_rad >= 0.0))
    e.push_back("kp must be finite and >= 0 N m/rad");
  if (!(std::isfinite(kd_nm_s_per_rad) && kd_nm_s_per_rad >= 0.0))
    e.push_back("kd must be finite and >= 0 N m s/rad");
  if (!finite_positive(max_torque_nm)) e.push_back("max_torque_nm must be finite and > 0 N m");
  if (!finite_positive(dt_s) || dt_s > 1.0) e.push_back("dt_s must be finite, > 0 and <= 1 s");
  if (!(std::isfinite(rom_min_rad) && std::isfinite(rom_max_rad) && rom_min_rad < rom_max_rad)) {
    e.push_back("range of motion must be finite with rom_min < rom_max");
  }
  if (admittance.form == ReferenceForm::Absolute && std::isfinite(admittance.equilibrium_rad) &&
      (admittance.equilibrium_rad < rom_min_rad || admittance.equilibrium_rad > rom_max_rad)) {
    e.push_back("admittance equilibrium must lie inside the range of motion");
  }
  if (!std::isfinite(gravity_moment_nm) || gravity_moment_nm < 0.0) {
    e.push_back("gravity_moment_nm must be finite and >= 0 N m");
  }
  if (!std::isfinite(thigh_angle_rad)) e.push_back("thigh_angle must be finite");
  if (!mode_known(default_mode)) e.push_back("default mode is unknown");
  return e;
}

Controller::Controller(const ControllerParams& params) : params_(params) {
  const auto problems = params_.validate();
  if (!problems.empty()) {
    std::string msg = "invalid controller parameters:";
    for (const auto& p : problems) msg += "\n  " + p;
    throw std::invalid_argument(msg);
  }
  // Chen eq. 21 as x' = A x + B u, x = (theta, thd), u = tau_h + K_d theta_eq:
  //   A = [0 1; -K/M -C/M],  B = [0; 1/M].
  // Zero-order hold on u over dt: exp([A B; 0 0] dt) = [Ad Bd; 0 1] (exact, stable for any dt
  // because the continuous system is).
  const AdmittanceParams& a = params_.admittance;
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  m(0, 1) = 1.0;
  m(1, 0) = -a.stiffness / a.mass;
  m(1, 1) = -a.damping / a.mass;
  m(1, 2) = 1.0 / a.mass;
  const Eigen::Matrix3d e = (m * params_.dt_s).exp();
  ad_ = {e(0, 0), e(0, 1), e(1, 0), e(1, 1)};
  bd_ = {e(0, 2), e(1, 2)};
}

ControllerState Controller::initial_state() const {
  ControllerState s;
  s.active_mode = Mode::Off;
  s.last_reference_rad = std::clamp(
      params_.admittance.form == ReferenceForm::Absolute ? params_.admittance.equilibrium_rad : 0.0,
      params_.rom_min_rad, params_.rom_max_rad);
  return s;
}

ControllerOutput Controller::step(const ControllerInput& in, ControllerState& st) const noexcept {
  const ControllerParams& p = params_;
  const AdmittanceParams& a = p.admittance;
  ControllerOutput out;

  const double angle = in.knee_angle_rad;
  const double velocity = in.knee_velocity_rad_s;
  const bool measured_ok = std::isfinite(angle) && std::isfinite(velocity);
  const bool mode_ok = mode_known(in.mode);
  // The estimate matters only in Admittance: Transparent stays usable without EMG.
  const bool estimate_ok = std::isfinite(in.human_torque_nm) && in.estimate_valid;

  // Safe output: motor torque off (mode Off), zero torque, finite reference. The state is marked
  // Off, so the next valid Admittance step re-enters bumplessly from the measured angle.
  auto safe = [&](ControllerOutput o) {
    o.status = Status::InputInvalid;
    o.flags |= kFlagInputInvalid;
    o.motor_on = false;
    o.mode = Mode::Off;
    o.torque_ref_nm = 0.0;
    o.reference_angle_rad = std::isfinite(angle) ? std::clamp(angle, p.rom_min_rad, p.rom_max_rad)
                                                 : st.last_reference_rad;
    o.reference_velocity_rad_s = 0.0;
    st.active_mode = Mode::Off;
    st.last_reference_rad = o.reference_angle_rad;
    return o;
  };

  if (!mode_ok || !measured_ok || (in.mode == Mode::Admittance && !estimate_ok)) return safe(out);

  if (in.mode != Mode::Admittance) {
    // Off: motor off. Transparent: motor on, zero torque reference. The reference follows the
    // measured angle (what Admittance would start from).
    out.mode = in.mode;
    out.motor_on = in.mode == Mode::Transparent;
    out.torque_ref_nm = 0.0;
    out.reference_angle_rad = angle;
    out.reference_velocity_rad_s = velocity;
    out.status = Status::Ok;
    st.active_mode = in.mode;
    st.last_reference_rad = std::clamp(angle, p.rom_min_rad, p.rom_max_rad);
    return out;
  }

  // --- Admittance ---
  const bool absolute = a.form == ReferenceForm::Absolute;
  if (st.active_mode != Mode::Admittance || !std::isfinite(st.position_rad) ||
      !std::isfinite(st.velocity_rad_s)) {
    // Bumpless entry: the reference starts at the measured angle and velocity, so the position
    // loop's torque is zero on the switching step.
    st.position_rad = absolute ? angle : 0.0;
    st.velocity_rad_s = absolute ? velocity : 0.0;
  }
  st.active_mode = Mode::Admittance;

  double ref = absolute ? st.position_rad : angle + st.position_rad;
  double ref_vel = absolute ? st.velocity_rad_s : velocity + st.velocity_rad_s;
  if (ref < p.rom_min_rad || ref > p.rom_max_rad) {
    // Chen Sec. II ROM 0..120 deg: clamp, stop, and keep the state on the limit (no wind-up).
    ref = std::clamp(ref, p.rom_min_rad, p.rom_max_rad);
    ref_vel = 0.0;
    st.position_rad = absolute ? ref : ref - angle;
    st.velocity_rad_s = 0.0;
    out.flags |= kFlagReferenceClamped;
  }

  // Position loop: tau_ref = Kp (th_ref - th) + Kd (thd_ref - thd) [+ gravity feed-forward].
  double tau = p.kp_nm_per_rad * (ref - angle) + p.kd_nm_s_per_rad * (ref_vel - velocity);
  if (p.gravity_ff) tau += p.gravity_moment_nm * std::sin(angle - p.thigh_angle_rad);
  if (!std::isfinite(tau)) return safe(out);
  if (std::abs(tau) > p.max_torque_nm) {
    tau = std::clamp(tau, -p.max_torque_nm, p.max_torque_nm);
    out.flags |= kFlagTorqueSaturated;
  }

  out.mode = Mode::Admittance;
  out.motor_on = true;
  out.torque_ref_nm = tau;
  out.reference_angle_rad = ref;
  out.reference_velocity_rad_s = ref_vel;
  out.status = (out.flags & kFlagTorqueSaturated) != 0    ? Status::TorqueSaturated
               : (out.flags & kFlagReferenceClamped) != 0 ? Status::ReferenceClamped
                                                          : Status::Ok;
  st.last_reference_rad = ref;

  // Advance Chen eq. 21 by one period with tau_h held (exact ZOH): x <- Ad x + Bd u.
  const double u = in.human_torque_nm + (absolute ? a.stiffness * a.equilibrium_rad : 0.0);
  const double x0 = st.position_rad, x1 = st.velocity_rad_s;
  st.position_rad = ad_[0] * x0 + ad_[1] * x1 + bd_[0] * u;
  st.velocity_rad_s = ad_[2] * x0 + ad_[3] * x1 + bd_[1] * u;
  return out;
}

std::string_view to_string(Mode m) noexcept {
  switch (m) {
    case Mode::Off:
      return "off";
    case Mode::Transparent:
      return "transparent";
    case Mode::Admittance:
      return "admittance";
  }
  return "unknown";
}

std::string_view to_string(Status s) noexcept {
  switch (s) {
    case Status::Ok:
      return "ok";
    case Status::ReferenceClamped:
      return "reference_clamped";
    case Status::TorqueSaturated:
      return "torque_saturated";
    case Status::InputInvalid:
      return "input_invalid";
  }
  return "unknown";
}

}  // namespace exo::control
