// exo::control — fixed-parameter admittance (Chen et al. eq. 21) and a joint position loop.
//
// Shape (see shared/STYLE.md): constant ControllerParams (validated once, every problem listed)
// -> constant Controller (exact discretisation precomputed) + mutable ControllerState;
// Controller::step(input, state) is noexcept, allocates nothing, never throws, never outputs NaN.
//
// Conventions: knee angle 0 rad = full extension, positive = flexion; positive torque = flexion
// torque (same as exo::emg). Range of motion 0..120 deg (Chen Sec. II, Karavas Sec. II).
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <numbers>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace exo::control {

inline constexpr double kDegToRad = std::numbers::pi / 180.0;

// What the admittance's coordinate is.
enum class ReferenceForm : std::uint8_t {
  // theta is the reference angle itself (default):
  //   M_d thdd + C_d thd + K_d (theta - theta_eq) = tau_h,   theta_ref = theta.
  // With tau_h = 0 the reference relaxes to theta_eq.
  Absolute = 0,
  // Chen eq. 21 read literally: the coordinate is q~ = q_d - q_a (reference minus measured):
  //   M_d q~'' + C_d q~' + K_d q~ = tau_h,   theta_ref = theta_measured + q~.
  // With tau_h = 0 the reference relaxes onto the measured angle; theta_eq must be 0.
  OffsetFromMeasured = 1,
};

struct AdmittanceParams {
  // Chen Sec. VI (treadmill trials): initial inertia, stiffness, damping 10, 60, 35; units are
  // not printed; taken as kg m^2, N m/rad and N m s/rad (zeta = 35 / (2 sqrt(60*10)) = 0.714,
  // natural frequency sqrt(60/10) = 2.45 rad/s).
  double mass = 10.0;            // M_d, kg m^2
  double damping = 35.0;         // C_d, N m s/rad
  double stiffness = 60.0;       // K_d, N m/rad
  double equilibrium_rad = 0.0;  // theta_eq, rest angle of the admittance (0 = full extension)
  ReferenceForm form = ReferenceForm::Absolute;

  std::vector<std::string> validate() const;
};

enum class Mode : std::uint8_t { Off = 0, Transparent = 1, Admittance = 2 };

struct ControllerParams {
  AdmittanceParams admittance;
  // Position loop tau = kp (th_ref - th) + kd (thd_ref - thd). Chosen for a shank (+ exoskeleton)
  // inertia J = 0.3..0.5 kg m^2: kp = 150 N m/rad, kd = 15 N m s/rad give
  //   omega_n = sqrt(kp / J) = 22.4..17.3 rad/s (3.6..2.8 Hz, ~7..9x the admittance's 2.45 rad/s)
  //   zeta = kd / (2 sqrt(kp J)) = 1.12..0.87 (well damped, no or < 1 % overshoot),
  // with J = 0.4 giving zeta = 0.97. 0.4 rad of error reaches the default 60 N m limit.
  double kp_nm_per_rad = 150.0;
  double kd_nm_s_per_rad = 15.0;
  double max_torque_nm = 60.0;  // |tau_ref| limit, below the SEA's 80 N m (Karavas Table I)
  double dt_s = 1e-3;           // control period (Chen Sec. V-A: controllers at 1000 Hz)
  double rom_min_rad = 0.0;     // Chen Sec. II: 0 deg (extension)
  double rom_max_rad = 120.0 * kDegToRad;  // .. 120 deg (flexion)

  // Optional gravity feed-forward (off by default): tau_ff = m g l * sin(th - thigh_angle),
  // compensating the shank's gravity torque -m g l sin(th - thigh_angle), where thigh_angle is
  // the thigh's inclination from vertical (0 standing, pi/2 seated), a constant here.
  // Cf. Karavas eq. 13, tau_g = (m_sh + m_lseg) g l_com sin(theta) for their set-up.
  bool gravity_ff = false;
  double gravity_moment_nm = 0.0;  // m g l_com, N m
  double thigh_angle_rad = 0.0;

  Mode default_mode = Mode::Off;  // mode a service starts in; step() obeys ControllerInput::mode

  std::vector<std::string> validate() const;
};

enum class Status : std::uint8_t {
  Ok = 0,
  ReferenceClamped = 1,  // admittance reference hit the range of motion (velocity zeroed)
  TorqueSaturated = 2,   // |tau_ref| limited to max_torque_nm
  InputInvalid = 3,      // non-finite input, invalid estimate in Admittance, or unknown mode
};

// ControllerOutput::flags: every condition of the step (Status shows the most severe).
enum StatusFlags : std::uint32_t {
  kFlagReferenceClamped = 1u << 0,
  kFlagTorqueSaturated = 1u << 1,
  kFlagInputInvalid = 1u << 2,
};

struct ControllerInput {
  Mode mode = Mode::Off;
  double human_torque_nm = 0.0;  // estimated human torque tau_h, + = flexion
  bool estimate_valid = false;   // e.g. exo::emg::EstimateOutput::valid
  double knee_angle_rad = 0.0;
  double knee_velocity_rad_s = 0.0;
};

struct ControllerOutput {
  bool motor_on = false;
  double torque_ref_nm = 0.0;
  // Admittance: the (ROM-clamped) admittance reference. Off / Transparent: the measured angle and
  // velocity (where Admittance would start). InputInvalid: last finite reference, velocity 0.
  double reference_angle_rad = 0.0;
  double reference_velocity_rad_s = 0.0;
  Status status = Status::Ok;
  std::uint32_t flags = 0;  // StatusFlags
  Mode mode = Mode::Off;    // mode actually applied (Off after InputInvalid)
};

struct ControllerState {
  // Admittance coordinate (Absolute: reference angle; OffsetFromMeasured: q_d - q_a), rad, rad/s.
  double position_rad = 0.0;
  double velocity_rad_s = 0.0;
  Mode active_mode = Mode::Off;     // mode applied on the previous step
  double last_reference_rad = 0.0;  // last finite reference, used when the angle input is bad
};

class Controller {
 public:
  // Throws std::invalid_argument (start-up only) listing params.validate()'s problems.
  explicit Controller(const ControllerParams& params);

  ControllerState initial_state() const;
  ControllerOutput step(const ControllerInput& input, ControllerState& state) const noexcept;

  const ControllerParams& params() const noexcept { return params_; }
  // Exact zero-order-hold discretisation x[k+1] = Ad x[k] + Bd u[k], x = (theta, thd),
  // u = tau_h + K_d theta_eq (row-major Ad).
  const std::array<double, 4>& ad() const noexcept { return ad_; }
  const std::array<double, 2>& bd() const noexcept { return bd_; }

 private:
  ControllerParams params_;
  std::array<double, 4> ad_{};
  std::array<double, 2> bd_{};
};

// Parameters from key/value configuration. Keys (all optional):
//   mass damping stiffness equilibrium_deg reference_form (absolute | offset)
//   kp kd max_torque_nm dt_s rom_min_deg rom_max_deg
//   gravity_ff (true | false) gravity_moment_nm thigh_angle_deg
//   mode (off | transparent | admittance) -> ControllerParams::default_mode
// Returns nullopt and appends one message per problem (unknown key named, non-numeric value,
// and everything ControllerParams::validate() finds).
std::optional<ControllerParams> params_from_config(const std::map<std::string, std::string>& kv,
                                                   std::vector<std::string>& errors);

std::string_view to_string(Mode m) noexcept;
std::string_view to_string(Status s) noexcept;

}  // namespace exo::control
