// exo::sim plant: leg + SEA or VSA + wearer + EMG synthesis. See plant.hpp for conventions.
#include "exo/sim/plant.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace exo::sim {
namespace {

constexpr double kPi = std::numbers::pi;

// Winter, Biomechanics and Motor Control of Human Movement, 4th ed., Table 4.1 (fractions of body
// mass M and of the segment length) and Fig. 4.1 (segment lengths as fractions of height H).
constexpr double kShankMassFraction = 0.0465;        // "leg"
constexpr double kShankLengthFraction = 0.246;       // knee to ankle, of H
constexpr double kShankComFraction = 0.433;          // from the proximal end (knee)
constexpr double kShankGyrationComFraction = 0.302;  // about the centre of mass
constexpr double kFootMassFraction = 0.0145;
constexpr double kFootLengthFraction = 0.152;  // of H
constexpr double kFootGyrationComFraction = 0.475;
constexpr double kAnkleHeightFraction = 0.039;  // of H

// Gait trajectory: knee flexion in degrees, q(p) = a0 + sum_n a_n cos(2 pi n p) + b_n sin(2 pi n
// p), p = phase in [0, 1), p = 0 at heel strike. Least-squares fit (6 harmonics, 0.3 deg RMS
// residual) of a piecewise-linear curve through key points of a normal adult knee flexion curve
// (Winter's normal-cadence knee angle; Perry & Burnfield): (0 %, 4), (5, 11), (10, 17), (15, 19.5),
// (20, 18), (25, 14.5), (30, 10.5), (35, 7), (40, 5), (45, 5.5), (50, 9), (55, 17), (60, 30), (65,
// 45), (70, 60), (73, 63), (76, 62), (80, 57), (85, 45), (90, 27), (95, 11) deg. The fitted curve:
// stance peak 19.0 deg at 15 %, minimum 5.1 deg at 42 %, swing peak 62.8 deg at 74 %.
constexpr double kGaitA0Deg = 23.8250;
constexpr std::array<double, 6> kGaitCosDeg{1.0386, -15.3144, -2.1706, -0.7461, -0.8006, -0.2405};
constexpr std::array<double, 6> kGaitSinDeg{-20.6953, 3.7956, 3.5980, 0.1860, 0.2532, 0.3848};

bool finite(double x) noexcept {
  return std::isfinite(x);
}

// Butterworth 2nd-order section (Q = 1/sqrt(2)) by the bilinear transform with prewarping.
BiquadCoefficients butterworth2(double cutoff_hz, double fs_hz, bool highpass) noexcept {
  const double k = std::tan(kPi * cutoff_hz / fs_hz);
  const double q = 1.0 / std::numbers::sqrt2;
  const double norm = 1.0 / (1.0 + k / q + k * k);
  BiquadCoefficients c;
  if (highpass) {
    c.b0 = norm;
    c.b1 = -2.0 * norm;
  } else {
    c.b0 = k * k * norm;
    c.b1 = 2.0 * c.b0;
  }
  c.b2 = c.b0;
  c.a1 = 2.0 * (k * k - 1.0) * norm;
  c.a2 = (1.0 - k / q + k * k) * norm;
  return c;
}

// Direct Form II transposed.
double biquad(const BiquadCoefficients& c, double x, BiquadState& s) noexcept {
  const double y = c.b0 * x + s.z1;
  s.z1 = c.b1 * x - c.a1 * y + s.z2;
  s.z2 = c.b2 * x - c.a2 * y;
  return y;
}

// Torque of a one-sided spring-damper stop: positive pushes back towards the allowed side.
// penetration > 0 when beyond the stop; penetration_rate = d(penetration)/dt. Never pulls.
double stop_torque(double penetration, double penetration_rate, double k, double b) noexcept {
  if (penetration <= 0.0) return 0.0;
  return std::max(0.0, k * penetration + b * penetration_rate);
}

void append(std::vector<std::string>& out, bool bad, const std::string& msg) {
  if (bad) out.push_back(msg);
}

std::string num(double x) {
  std::ostringstream os;
  os << x;
  return os.str();
}

namespace act = exo::actuators;

// Extremes of the local stiffness over the mechanism's travel and +-max deflection. The stiffest
// point bounds the sub-step (omega h), the softest must stay > 0 so that the spring is monotonic
// and its inverse (the torque loop's reference deflection) unique. A grid, not an optimiser: the
// four models vary smoothly and the stability margin (omega h <= 0.5 against the ~0.09 of the
// defaults) dwarfs what a grid can miss between points. Start-up only.
struct StiffnessExtremes {
  double min_nm_per_rad = 0.0;
  double max_nm_per_rad = 0.0;
};

StiffnessExtremes stiffness_extremes(const act::Actuator& a) {
  constexpr int kSetpoints = 16, kDeflections = 64;
  const act::SetpointRange travel = a.setpoint_range();
  const double lim = a.max_deflection_rad();
  StiffnessExtremes x{std::numeric_limits<double>::infinity(),
                      -std::numeric_limits<double>::infinity()};
  for (int i = 0; i <= kSetpoints; ++i) {
    const double sp = travel.min + (travel.max - travel.min) * i / kSetpoints;
    for (int j = -kDeflections; j <= kDeflections; ++j) {
      const double k = a.stiffness_from_setpoint(sp, lim * j / kDeflections);
      if (!finite(k))
        return {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN()};
      x.min_nm_per_rad = std::min(x.min_nm_per_rad, k);
      x.max_nm_per_rad = std::max(x.max_nm_per_rad, k);
    }
  }
  return x;
}

// 8-point Gauss-Legendre on [-1, 1]: integrates the elastic torque to its energy (no model
// gives energy in closed form through the common interface) with an error far below the
// sub-step integration's, for curves as smooth as these over at most 60 deg.
constexpr std::array<double, 4> kGaussNodes{0.1834346424956498, 0.5255324099163290,
                                            0.7966664774136267, 0.9602898564975363};
constexpr std::array<double, 4> kGaussWeights{0.3626837833783620, 0.3137066458778873,
                                              0.2223810344533745, 0.1012285362903763};

// Upper bound of the safeguarded Newton iterations of the deflection inverse. From the
// linearisation at zero deflection the four default models converge in <= 9 (the NLVSA's
// softening curve near its limit takes a few bisection steps first, the others <= 7 Newton
// steps); the rest is room for bisections (each halves the bracket) should a user's parameters
// bend a curve more. A bound, not a fixed count: the loop ends once a step is below 1e-15 lim.
constexpr int kInverseMaxIterations = 40;

}  // namespace

// ---------------------------------------------------------------------------------------------
LegModel LegModel::from_subject(const SubjectParams& subject, const ExoSegmentParams& exo) {
  const double m = subject.body_mass_kg;
  const double h = subject.height_m;
  LegModel leg;
  // Shank (Winter Table 4.1 "leg"; Fig. 4.1 length 0.246 H).
  leg.shank_mass_kg = kShankMassFraction * m;
  leg.shank_length_m = kShankLengthFraction * h;
  leg.shank_com_from_knee_m = kShankComFraction * leg.shank_length_m;
  const double rho_shank = kShankGyrationComFraction * leg.shank_length_m;
  leg.shank_inertia_com_kg_m2 = leg.shank_mass_kg * rho_shank * rho_shank;
  // Foot (Winter Table 4.1 "foot"; Fig. 4.1 foot length 0.152 H, ankle height 0.039 H).
  leg.foot_mass_kg = kFootMassFraction * m;
  leg.foot_length_m = kFootLengthFraction * h;
  leg.foot_com_from_knee_m = leg.shank_length_m + 0.5 * kAnkleHeightFraction * h;
  const double rho_foot = kFootGyrationComFraction * leg.foot_length_m;
  leg.foot_inertia_com_kg_m2 = leg.foot_mass_kg * rho_foot * rho_foot;
  leg.exo = exo;

  // Lumped about the knee (parallel-axis theorem).
  leg.human_mass_kg = leg.shank_mass_kg + leg.foot_mass_kg;
  leg.human_first_moment_kg_m =
      leg.shank_mass_kg * leg.shank_com_from_knee_m + leg.foot_mass_kg * leg.foot_com_from_knee_m;
  leg.human_inertia_kg_m2 =
      leg.shank_inertia_com_kg_m2 +
      leg.shank_mass_kg * leg.shank_com_from_knee_m * leg.shank_com_from_knee_m +
      leg.foot_inertia_com_kg_m2 +
      leg.foot_mass_kg * leg.foot_com_from_knee_m * leg.foot_com_from_knee_m;
  leg.total_mass_kg = leg.human_mass_kg + exo.mass_kg;
  leg.total_first_moment_kg_m = leg.human_first_moment_kg_m + exo.mass_kg * exo.com_from_knee_m;
  leg.total_inertia_kg_m2 = leg.human_inertia_kg_m2 + exo.inertia_com_kg_m2 +
                            exo.mass_kg * exo.com_from_knee_m * exo.com_from_knee_m;
  return leg;
}

// ---------------------------------------------------------------------------------------------
double GaitParams::cycle_duration_s() const noexcept {
  if (cycle_duration_override_s > 0.0) return cycle_duration_override_s;
  return reference_cycle_duration_s * std::sqrt(reference_speed_kmh / speed_kmh);
}

double GaitParams::amplitude_scale() const noexcept {
  return std::clamp(0.9 + 0.025 * speed_kmh, 0.85, 1.05);
}

double GaitParams::stance_knee_moment_nm(double phase, double body_mass_kg) const noexcept {
  auto bump = [phase](double centre, double width) noexcept {
    double d = phase - centre;  // periodic distance in [-0.5, 0.5)
    d -= std::floor(d + 0.5);
    return std::exp(-(d / width) * (d / width));
  };
  const double speed_factor = std::clamp(speed_kmh / reference_speed_kmh, 0.0, 1.0);
  return body_mass_kg * speed_factor *
         (loading_response_moment_nm_per_kg * bump(0.12, 0.06) -
          terminal_stance_moment_nm_per_kg * bump(0.45, 0.07));
}

GaitReference gait_reference(const GaitParams& gait, double time_s) noexcept {
  GaitReference r;
  const double period = gait.cycle_duration_s();
  if (!(period > 0.0) || !finite(period) || !finite(time_s)) return r;
  double phase = std::fmod(time_s / period, 1.0);
  if (phase < 0.0) phase += 1.0;
  const double w = 2.0 * kPi / period;  // rad/s
  const double scale = gait.amplitude_scale() * kDegToRad;
  double q = kGaitA0Deg, qd = 0.0, qdd = 0.0;
  for (std::size_t i = 0; i < kGaitCosDeg.size(); ++i) {
    const double n = static_cast<double>(i + 1);
    const double arg = 2.0 * kPi * n * phase;
    const double c = std::cos(arg), s = std::sin(arg);
    q += kGaitCosDeg[i] * c + kGaitSinDeg[i] * s;
    qd += n * w * (-kGaitCosDeg[i] * s + kGaitSinDeg[i] * c);
    qdd += -(n * w) * (n * w) * (kGaitCosDeg[i] * c + kGaitSinDeg[i] * s);
  }
  r.angle_rad = scale * q;
  r.velocity_rad_s = scale * qd;
  r.acceleration_rad_s2 = scale * qdd;
  r.phase = phase;
  return r;
}

// ---------------------------------------------------------------------------------------------
std::vector<std::string> validate(const PlantParams& p) {
  std::vector<std::string> e;
  auto pos = [&](double v, const char* name) {
    append(e, !(finite(v) && v > 0.0),
           std::string(name) + " must be finite and > 0, got " + num(v));
  };
  auto nonneg = [&](double v, const char* name) {
    append(e, !(finite(v) && v >= 0.0),
           std::string(name) + " must be finite and >= 0, got " + num(v));
  };
  pos(p.subject.body_mass_kg, "subject.body_mass_kg");
  pos(p.subject.height_m, "subject.height_m");
  append(e,
         finite(p.subject.body_mass_kg) &&
             (p.subject.body_mass_kg < 20.0 || p.subject.body_mass_kg > 250.0),
         "subject.body_mass_kg outside the plausible adult range 20..250 kg: " +
             num(p.subject.body_mass_kg));
  append(
      e, finite(p.subject.height_m) && (p.subject.height_m < 1.0 || p.subject.height_m > 2.3),
      "subject.height_m outside the plausible adult range 1.0..2.3 m: " + num(p.subject.height_m));
  nonneg(p.exo_segment.mass_kg, "exo_segment.mass_kg");
  nonneg(p.exo_segment.com_from_knee_m, "exo_segment.com_from_knee_m");
  nonneg(p.exo_segment.inertia_com_kg_m2, "exo_segment.inertia_com_kg_m2");

  append(e, !finite(p.leg.thigh_angle_rad), "leg.thigh_angle_rad must be finite");
  nonneg(p.leg.joint_damping_nm_s_per_rad, "leg.joint_damping_nm_s_per_rad");
  append(e,
         !(finite(p.leg.min_angle_rad) && finite(p.leg.max_angle_rad) &&
           p.leg.min_angle_rad < p.leg.max_angle_rad),
         "leg.min_angle_rad must be finite and < leg.max_angle_rad");
  pos(p.leg.stop_stiffness_nm_per_rad, "leg.stop_stiffness_nm_per_rad");
  nonneg(p.leg.stop_damping_nm_s_per_rad, "leg.stop_damping_nm_s_per_rad");

  pos(p.sea.spring_stiffness_nm_per_rad, "sea.spring_stiffness_nm_per_rad");
  pos(p.sea.max_deflection_rad, "sea.max_deflection_rad");
  pos(p.sea.max_spring_torque_nm, "sea.max_spring_torque_nm");
  pos(p.sea.deflection_stop_stiffness_nm_per_rad, "sea.deflection_stop_stiffness_nm_per_rad");
  nonneg(p.sea.deflection_stop_damping_nm_s_per_rad, "sea.deflection_stop_damping_nm_s_per_rad");
  pos(p.sea.torque_gain_rad_s_per_nm, "sea.torque_gain_rad_s_per_nm");
  pos(p.sea.velocity_loop_time_constant_s, "sea.velocity_loop_time_constant_s");
  pos(p.sea.max_motor_velocity_rad_s, "sea.max_motor_velocity_rad_s");
  pos(p.sea.max_motor_torque_nm, "sea.max_motor_torque_nm");
  pos(p.sea.rotor_inertia_kg_m2, "sea.rotor_inertia_kg_m2");
  nonneg(p.sea.rotor_damping_nm_s_per_rad, "sea.rotor_damping_nm_s_per_rad");

  const auto mode = static_cast<uint8_t>(p.wearer.mode);
  append(e, mode > static_cast<uint8_t>(WearerMode::Hold), "wearer.mode is not a known WearerMode");
  nonneg(p.wearer.kp_nm_per_rad, "wearer.kp_nm_per_rad");
  nonneg(p.wearer.kd_nm_s_per_rad, "wearer.kd_nm_s_per_rad");
  pos(p.wearer.max_torque_nm, "wearer.max_torque_nm");
  append(e, !finite(p.wearer.constant_torque_nm), "wearer.constant_torque_nm must be finite");
  append(e,
         !(finite(p.wearer.hold_angle_rad) && p.wearer.hold_angle_rad >= p.leg.min_angle_rad &&
           p.wearer.hold_angle_rad <= p.leg.max_angle_rad),
         "wearer.hold_angle_rad must lie within [leg.min_angle_rad, leg.max_angle_rad]");
  nonneg(p.wearer.hold_kp_nm_per_rad, "wearer.hold_kp_nm_per_rad");
  nonneg(p.wearer.hold_kd_nm_s_per_rad, "wearer.hold_kd_nm_s_per_rad");
  append(e,
         !(finite(p.wearer.electromechanical_delay_s) && p.wearer.electromechanical_delay_s >= 0.0 &&
           p.wearer.electromechanical_delay_s <= 0.2),
         "wearer.electromechanical_delay_s must be in [0, 0.2] s, got " +
             num(p.wearer.electromechanical_delay_s));

  append(e, !(finite(p.gait.speed_kmh) && p.gait.speed_kmh > 0.0 && p.gait.speed_kmh <= 8.0),
         "gait.speed_kmh must be in (0, 8] km/h (walking), got " + num(p.gait.speed_kmh));
  pos(p.gait.reference_speed_kmh, "gait.reference_speed_kmh");
  pos(p.gait.reference_cycle_duration_s, "gait.reference_cycle_duration_s");
  nonneg(p.gait.cycle_duration_override_s, "gait.cycle_duration_override_s");
  nonneg(p.gait.loading_response_moment_nm_per_kg, "gait.loading_response_moment_nm_per_kg");
  nonneg(p.gait.terminal_stance_moment_nm_per_kg, "gait.terminal_stance_moment_nm_per_kg");

  for (int c = 0; c < kEmgChannels; ++c) {
    const double a = p.emg.amplitude_mv[static_cast<std::size_t>(c)];
    append(e, !(finite(a) && a >= 0.0),
           "emg.amplitude_mv[" + std::to_string(c) + "] must be finite and >= 0, got " + num(a));
  }
  nonneg(p.emg.sensor_noise_mv, "emg.sensor_noise_mv");
  append(
      e,
      !(finite(p.emg.co_contraction) && p.emg.co_contraction >= 0.0 && p.emg.co_contraction < 1.0),
      "emg.co_contraction must be in [0, 1)");

  const bool dt_ok = finite(p.dt_s) && p.dt_s > 0.0 && p.dt_s <= 0.01;
  append(e, !dt_ok, "dt_s must be in (0, 0.01] s, got " + num(p.dt_s));
  append(e, p.substeps < 1 || p.substeps > 1000,
         "substeps must be in [1, 1000], got " + std::to_string(p.substeps));
  if (dt_ok) {
    const double nyquist = 0.5 / p.dt_s;
    append(e,
           !(finite(p.emg.band_low_hz) && finite(p.emg.band_high_hz) && p.emg.band_low_hz > 0.0 &&
             p.emg.band_low_hz < p.emg.band_high_hz && p.emg.band_high_hz < nyquist),
           "emg band must satisfy 0 < band_low_hz < band_high_hz < fs/2 = " + num(nyquist) + " Hz");
  }

  // The variable-stiffness actuator: its own parameters, then what the plant needs of it.
  double elastic_stiffness_max = p.sea.spring_stiffness_nm_per_rad;
  std::string spring_name = "SEA";
  if (p.vsa) {
    const std::vector<std::string> own = p.vsa->actuator.validate();
    for (const std::string& m : own) e.push_back("vsa.actuator: " + m);
    std::optional<act::Actuator> a;
    if (own.empty()) {
      try {
        a.emplace(p.vsa->actuator);
      } catch (const std::exception& ex) {
        e.push_back(std::string("vsa.actuator: ") + ex.what());
      }
    }
    if (a) {
      spring_name = std::string(a->name());
      for (const std::string& m : a->mechanism_motor_params().validate())
        e.push_back("vsa stiffness motor: " + m);
      const act::SetpointRange travel = a->setpoint_range();
      if (p.vsa->initial_setpoint) {
        const double sp = *p.vsa->initial_setpoint;
        append(e, !(finite(sp) && sp >= travel.min && sp <= travel.max),
               "vsa.initial_setpoint must lie within the " + spring_name + " travel [" +
                   num(travel.min) + ", " + num(travel.max) + "] " + std::string(travel.unit) +
                   ", got " + num(sp));
      }
      const StiffnessExtremes k = stiffness_extremes(*a);
      append(e, !(k.min_nm_per_rad > 0.0),
             "vsa: the " + spring_name + " stiffness must be > 0 over its travel and +-" +
                 num(a->max_deflection_rad()) + " rad (min " + num(k.min_nm_per_rad) +
                 " N m/rad): the torque loop inverts the torque-deflection curve");
      elastic_stiffness_max = k.max_nm_per_rad;
      // The drive cancels the spring's reaction on the rotor; at the elastic limit it must have
      // torque left to accelerate it.
      append(e, !(a->max_torque_nm() < p.sea.max_motor_torque_nm),
             "vsa: the " + spring_name + " elastic torque limit " + num(a->max_torque_nm()) +
                 " N m must be below sea.max_motor_torque_nm " + num(p.sea.max_motor_torque_nm));
    }
  }

  // The wearer's muscles: a usable model whose channels are the plant's EMG channels.
  if (p.muscles) {
    for (const std::string& m : p.muscles->validate()) e.push_back("muscles: " + m);
    static constexpr std::array<std::string_view, kEmgChannels> kNames{"vm", "vl", "bf", "st"};
    bool order_ok = p.muscles->muscle_count == static_cast<std::size_t>(kEmgChannels);
    for (std::size_t c = 0; order_ok && c < kNames.size(); ++c)
      order_ok = p.muscles->muscles[c].name == kNames[c] &&
                 (p.muscles->muscles[c].group == emg::msk::MuscleGroup::Extensor) == (c < 2);
    append(e, !order_ok,
           "muscles: expected the four muscles vm, vl (extensors), bf, st (flexors) in the EMG "
           "channel order, got " + std::to_string(p.muscles->muscle_count) + " muscles of model " +
               p.muscles->model_name);
  }

  // Numerical stability of the sub-step integration (semi-implicit Euler needs omega*h < 2;
  // keep a wide margin so stop contacts are resolved).
  if (e.empty()) {
    const LegModel leg = LegModel::from_subject(p.subject, p.exo_segment);
    const double h = p.dt_s / p.substeps;
    // The deflection stop adds to the spring's tangent (plant.cpp extends the spring linearly
    // beyond max deflection), so the stiffest contact is the stiffest spring point plus the stop.
    const double k_spring = elastic_stiffness_max + p.sea.deflection_stop_stiffness_nm_per_rad;
    const double w_spring =
        std::sqrt(k_spring * (1.0 / leg.total_inertia_kg_m2 + 1.0 / p.sea.rotor_inertia_kg_m2));
    const double w_stop = std::sqrt(p.leg.stop_stiffness_nm_per_rad / leg.total_inertia_kg_m2);
    append(e, w_spring * h > 0.5,
           "sub-step too long for the " + spring_name + " spring/deflection stop: omega*h = " +
               num(w_spring * h) + " > 0.5 (increase substeps or lower the stiffness)");
    append(e, w_stop * h > 0.5,
           "sub-step too long for the joint stops: omega*h = " + num(w_stop * h) + " > 0.5");
    append(e, h / p.sea.velocity_loop_time_constant_s > 0.5,
           "sub-step too long for the velocity loop time constant");
    const double damp_leg = (p.leg.joint_damping_nm_s_per_rad + p.leg.stop_damping_nm_s_per_rad +
                             p.sea.deflection_stop_damping_nm_s_per_rad) *
                            h / leg.total_inertia_kg_m2;
    const double damp_rotor =
        (p.sea.rotor_damping_nm_s_per_rad + p.sea.deflection_stop_damping_nm_s_per_rad) * h /
        p.sea.rotor_inertia_kg_m2;
    append(e, damp_leg > 0.5 || damp_rotor > 0.5, "sub-step too long for the dampers: b*h/I > 0.5");
    const double human_kd = std::max(p.wearer.kd_nm_s_per_rad, p.wearer.hold_kd_nm_s_per_rad);
    const double human_kp = std::max(p.wearer.kp_nm_per_rad, p.wearer.hold_kp_nm_per_rad);
    append(e,
           human_kd * p.dt_s / leg.total_inertia_kg_m2 > 0.5 ||
               std::sqrt(human_kp / leg.total_inertia_kg_m2) * p.dt_s > 0.3,
           "wearer PD gains too high for the step period dt_s (the wearer acts at 1/dt_s)");
  }
  return e;
}

// ---------------------------------------------------------------------------------------------
Plant::Plant(const PlantParams& params) : params_(params) {
  const std::vector<std::string> problems = validate(params);
  if (!problems.empty()) {
    std::string msg = "exo::sim::Plant: invalid parameters:";
    for (const auto& p : problems) msg += "\n  - " + p;
    throw std::invalid_argument(msg);
  }
  leg_ = LegModel::from_subject(params_.subject, params_.exo_segment);
  const SeaParams& sea = params_.sea;
  // omega_cmd = qd + k_t K (delta_ref - delta): with k_t = (k_t K)_SEA / K the product is the
  // SEA's (60 1/s with the defaults) for every actuator and every stiffness, so the torque loop
  // keeps its bandwidth and damping (zeta = 1 / (2 sqrt(k_t K T_v)) = 1.2) and the stiffness
  // cancels out of the loop.
  torque_loop_gain_per_s_ = sea.torque_gain_rad_s_per_nm * sea.spring_stiffness_nm_per_rad;
  max_spring_torque_nm_ = sea.max_spring_torque_nm;
  if (params_.vsa) {
    actuator_.emplace(params_.vsa->actuator);
    mechanism_.emplace(actuator_->mechanism_motor_params());
    vsa_initial_setpoint_ = params_.vsa->initial_setpoint.value_or(actuator_->setpoint_range().min);
    vsa_max_deflection_rad_ = actuator_->max_deflection_rad();
    max_spring_torque_nm_ = actuator_->max_torque_nm();
  }
  if (params_.muscles) muscle_values_ = emg::msk::model_values(*params_.muscles);
  const double fs = 1.0 / params_.dt_s;
  emg_highpass_ = butterworth2(params_.emg.band_low_hz, fs, true);
  emg_lowpass_ = butterworth2(params_.emg.band_high_hz, fs, false);
  // Noise gain: sum of the squared impulse response of the band pass (variance of its output for
  // unit-variance white input); the synthesised EMG is scaled by 1/sqrt(gain) so that its RMS is
  // amplitude_mv * activation.
  BiquadState hp{}, lp{};
  double energy = 0.0;
  for (int n = 0; n < 20000; ++n) {
    const double y = biquad(emg_lowpass_, biquad(emg_highpass_, n == 0 ? 1.0 : 0.0, hp), lp);
    energy += y * y;
  }
  emg_noise_gain_ = energy > 0.0 ? 1.0 / std::sqrt(energy) : 1.0;
}

PlantState Plant::initial_state_at(double knee_angle_rad, double knee_velocity_rad_s) const {
  PlantState s;
  s.knee_angle_rad = knee_angle_rad;
  s.knee_velocity_rad_s = knee_velocity_rad_s;
  s.motor_angle_rad = knee_angle_rad;
  s.motor_velocity_rad_s = knee_velocity_rad_s;
  if (mechanism_) s.mechanism = mechanism_->initial_state(vsa_initial_setpoint_);
  s.rng.seed(params_.emg.seed);
  s.normal.reset();
  return s;
}

PlantState Plant::initial_state() const {
  const GaitReference r = gait_reference(params_.gait, 0.0);
  switch (params_.wearer.mode) {
    case WearerMode::Gait:
      return initial_state_at(r.angle_rad, r.velocity_rad_s);
    case WearerMode::Hold:
      return initial_state_at(params_.wearer.hold_angle_rad, 0.0);
    case WearerMode::Passive:
    case WearerMode::ConstantTorque:
      break;
  }
  return initial_state_at(r.angle_rad, 0.0);
}

double Plant::gravity_torque_nm(double knee_angle_rad) const noexcept {
  // Knee row of Chen eq. 17 with the thigh held still (q1 = thigh angle, qd1 = qdd1 = 0): the
  // gravity term m2 g r_c2 sin(q1 - q2); Karavas eq. 13: (m_sh + m_lseg) g l_com sin(theta).
  // In our sign convention it acts as a torque of m g l_c sin(thigh - q) in the flexion direction
  // (thigh vertical: -m g l_c sin(q), pulling the shank back towards hanging straight down).
  return leg_.total_first_moment_kg_m * kGravity_m_s2 *
         std::sin(params_.leg.thigh_angle_rad - knee_angle_rad);
}

double Plant::vsa_spring_torque_nm(double setpoint, double deflection_rad, double deflection_rate,
                                   bool& on_stop) const noexcept {
  const act::Actuator& a = *actuator_;
  const double excess = std::abs(deflection_rad) - vsa_max_deflection_rad_;
  if (!(excess > 0.0)) return a.torque_from_deflection(setpoint, deflection_rad);
  // Beyond max deflection the spring continues along its tangent (the SEA's linear spring does
  // the same) and the stop acts on top: beyond the edge the models are not valid, and the NLVSA's
  // curve would turn over at 45 deg.
  on_stop = true;
  const SeaParams& sea = params_.sea;
  const double sgn = deflection_rad > 0.0 ? 1.0 : -1.0;
  const double edge = sgn * vsa_max_deflection_rad_;
  return a.torque_from_deflection(setpoint, edge) +
         sgn * (a.stiffness_from_setpoint(setpoint, edge) * excess +
                stop_torque(excess, sgn * deflection_rate, sea.deflection_stop_stiffness_nm_per_rad,
                            sea.deflection_stop_damping_nm_s_per_rad));
}

double Plant::spring_torque_nm(double deflection_rad, double setpoint) const noexcept {
  if (!actuator_) return spring_torque_nm(deflection_rad);
  bool on_stop = false;
  return vsa_spring_torque_nm(setpoint, deflection_rad, 0.0, on_stop);
}

double Plant::spring_stiffness_nm_per_rad(double deflection_rad, double setpoint) const noexcept {
  if (!actuator_) return params_.sea.spring_stiffness_nm_per_rad;
  const double d = std::clamp(deflection_rad, -vsa_max_deflection_rad_, vsa_max_deflection_rad_);
  return actuator_->stiffness_from_setpoint(setpoint, d);
}

double Plant::deflection_for_torque_rad(double torque_nm, double setpoint) const noexcept {
  const SeaParams& sea = params_.sea;
  if (!actuator_) {
    // Inverse of the static spring characteristic (linear, then the stop).
    double delta_ref = torque_nm / sea.spring_stiffness_nm_per_rad;
    const double tau_at_limit = sea.spring_stiffness_nm_per_rad * sea.max_deflection_rad;
    if (std::abs(torque_nm) > tau_at_limit) {
      delta_ref = std::copysign(
          sea.max_deflection_rad +
              (std::abs(torque_nm) - tau_at_limit) /
                  (sea.spring_stiffness_nm_per_rad + sea.deflection_stop_stiffness_nm_per_rad),
          torque_nm);
    }
    return delta_ref;
  }
  if (!(finite(torque_nm) && finite(setpoint))) return 0.0;
  const act::Actuator& a = *actuator_;
  const double lim = vsa_max_deflection_rad_;
  const double sgn = torque_nm < 0.0 ? -1.0 : 1.0;
  const double target = std::abs(torque_nm);
  const double edge = sgn * lim;
  const double at_edge = sgn * a.torque_from_deflection(setpoint, edge);
  if (target >= at_edge) {
    // On the tangent + stop beyond the edge (vsa_spring_torque_nm), linear in the excess.
    const double k =
        a.stiffness_from_setpoint(setpoint, edge) + sea.deflection_stop_stiffness_nm_per_rad;
    return edge + sgn * (target - at_edge) / k;
  }
  // Solve g(y) = sgn f(sgn y) = target for y in [0, lim]: g(0) = 0 < target < g(lim) and g is
  // increasing (validate() checks the stiffness > 0), so the bracket always holds the root.
  // Safeguarded Newton: a Newton step that leaves the bracket is replaced by bisection.
  double lo = 0.0, hi = lim;
  double y = std::clamp(target / a.stiffness_from_setpoint(setpoint, 0.0), lo, hi);
  for (int i = 0; i < kInverseMaxIterations; ++i) {
    const double r = sgn * a.torque_from_deflection(setpoint, sgn * y) - target;
    if (r == 0.0) break;
    if (r > 0.0) {
      hi = y;
    } else {
      lo = y;
    }
    const double next = y - r / a.stiffness_from_setpoint(setpoint, sgn * y);
    // Converged before the bracket test: at the root the step is below the last bit, so the
    // Newton point equals the bracket end just set and would be thrown away for a bisection.
    if (std::abs(next - y) <= 1e-15 * lim) {
      y = std::clamp(next, lo, hi);
      break;
    }
    y = next > lo && next < hi ? next : 0.5 * (lo + hi);
  }
  return sgn * y;
}

double Plant::spring_energy_j(double deflection_rad, double setpoint) const noexcept {
  const SeaParams& sea = params_.sea;
  if (!actuator_) {
    double elastic = 0.5 * sea.spring_stiffness_nm_per_rad * deflection_rad * deflection_rad;
    const double excess = std::abs(deflection_rad) - sea.max_deflection_rad;
    if (excess > 0.0) elastic += 0.5 * sea.deflection_stop_stiffness_nm_per_rad * excess * excess;
    return elastic;
  }
  const act::Actuator& a = *actuator_;
  const double lim = vsa_max_deflection_rad_;
  const double d = std::clamp(deflection_rad, -lim, lim);
  // Integral of f from 0 to d (Gauss-Legendre, nodes symmetric about d / 2).
  double spring = 0.0;
  for (std::size_t i = 0; i < kGaussNodes.size(); ++i) {
    const double u = 0.5 * d * kGaussNodes[i];
    spring += kGaussWeights[i] * (a.torque_from_deflection(setpoint, 0.5 * d + u) +
                                  a.torque_from_deflection(setpoint, 0.5 * d - u));
  }
  spring *= 0.5 * d;
  const double excess = std::abs(deflection_rad) - lim;
  if (excess > 0.0) {
    // Tangent line and stop beyond the edge, integrated exactly.
    spring +=
        std::abs(a.torque_from_deflection(setpoint, d)) * excess +
        0.5 * (a.stiffness_from_setpoint(setpoint, d) + sea.deflection_stop_stiffness_nm_per_rad) *
            excess * excess;
  }
  return spring;
}

double Plant::spring_torque_nm(double deflection_rad) const noexcept {
  if (actuator_) return spring_torque_nm(deflection_rad, vsa_initial_setpoint_);
  const SeaParams& sea = params_.sea;
  // Karavas eq. 1: tau_s = K_S * deflection, plus the one-sided stop beyond max deflection.
  double tau = sea.spring_stiffness_nm_per_rad * deflection_rad;
  const double excess = std::abs(deflection_rad) - sea.max_deflection_rad;
  if (excess > 0.0)
    tau += std::copysign(sea.deflection_stop_stiffness_nm_per_rad * excess, deflection_rad);
  return tau;
}

double Plant::mechanical_energy_j(const PlantState& s) const noexcept {
  const double q = s.knee_angle_rad;
  const double kinetic =
      0.5 * leg_.total_inertia_kg_m2 * s.knee_velocity_rad_s * s.knee_velocity_rad_s +
      0.5 * params_.sea.rotor_inertia_kg_m2 * s.motor_velocity_rad_s * s.motor_velocity_rad_s;
  // Potential of the generalized gravity torque m g l sin(thigh - q): V = -m g l cos(thigh - q).
  const double gravity =
      -leg_.total_first_moment_kg_m * kGravity_m_s2 * std::cos(params_.leg.thigh_angle_rad - q);
  const double delta = s.motor_angle_rad - q;
  double elastic = spring_energy_j(delta, s.mechanism.setpoint);
  const double pen_ext = params_.leg.min_angle_rad - q;
  const double pen_flex = q - params_.leg.max_angle_rad;
  if (pen_ext > 0.0) elastic += 0.5 * params_.leg.stop_stiffness_nm_per_rad * pen_ext * pen_ext;
  if (pen_flex > 0.0) elastic += 0.5 * params_.leg.stop_stiffness_nm_per_rad * pen_flex * pen_flex;
  return kinetic + gravity + elastic;
}

// ---------------------------------------------------------------------------------------------
bool Plant::valid_scenario(const ScenarioInput& sc) noexcept {
  return sc.active && finite(sc.thigh_angle_rad) && finite(sc.desired_angle_rad) &&
         finite(sc.desired_velocity_rad_s) && finite(sc.desired_acceleration_rad_s2) &&
         finite(sc.rig_stiffness_nm_per_rad) && finite(sc.rig_equilibrium_rad) &&
         finite(sc.rig_damping_nm_s_per_rad) && finite(sc.external_torque_nm) &&
         finite(sc.co_contraction);
}

bool Plant::prepared_for(const ScenarioInput& scenario, const PlantState& s) noexcept {
  return s.prepared.ready && s.prepared.step == s.step_count && s.prepared.scenario == scenario;
}

const PreparedWearer& Plant::prepare_wearer(const ScenarioInput& scenario, PlantState& s) const noexcept {
  if (!prepared_for(scenario, s)) {
    PreparedWearer w;
    wearer_step(scenario, s, w);
    w.ready = true;
    w.step = s.step_count;
    w.scenario = scenario;
    s.prepared = w;
  }
  return s.prepared;
}

// The wearer's part of a step: their torque on the knee and the EMG of the step. It depends on
// the state at the start of the step and the protocol, never on the actuator command (see
// prepare_wearer).
void Plant::wearer_step(const ScenarioInput& sc, PlantState& s, PreparedWearer& w) const noexcept {
  const PlantParams& p = params_;
  const LegParams& lp = p.leg;
  const WearerParams& wp = p.wearer;
  const bool scenario = valid_scenario(sc);
  const double thigh = scenario ? sc.thigh_angle_rad : lp.thigh_angle_rad;
  const double rig_k = scenario ? sc.rig_stiffness_nm_per_rad : 0.0;
  const double rig_d = scenario ? sc.rig_damping_nm_s_per_rad : 0.0;
  const double rig_eq = scenario ? sc.rig_equilibrium_rad : 0.0;
  // The antagonists' excitation: the scenario's co-contraction level when it sets one.
  const double co_contraction =
      scenario && sc.co_contraction > 0.0 ? std::min(sc.co_contraction, 1.0) : p.emg.co_contraction;
  const double t0 = s.time_s(p.dt_s);
  const double q0 = s.knee_angle_rad, qd0 = s.knee_velocity_rad_s;
  double tau_ff = 0.0, tau_human = 0.0, tau_external = 0.0;
  bool saturated = false;
  // The drive the EMG shows (WearerParams::electromechanical_delay_s) and the pose it is solved
  // at; NaN = the drive acting now.
  double emg_demand = std::numeric_limits<double>::quiet_NaN();
  double emg_pose_angle = q0, emg_pose_velocity = qd0;
  // Wearer's internal model: own shank + foot only, NOT the exoskeleton (Chen eq. 17 knee row
  // with the thigh still): tau = I_h qdd + b qd - m_h g l_h sin(thigh - q).
  auto human_inverse_dynamics = [&](double q, double qd, double qdd) noexcept {
    return leg_.human_inertia_kg_m2 * qdd + lp.joint_damping_nm_s_per_rad * qd -
           leg_.human_first_moment_kg_m * kGravity_m_s2 * std::sin(thigh - q);
  };
  if (scenario) {
    // The protocol's motion with the rig's spring at the intended angle and the external load
    // (held over the step) in the feed-forward.
    const double rig_expected =
        -rig_k * (sc.desired_angle_rad - rig_eq) - rig_d * sc.desired_velocity_rad_s;
    tau_external = sc.external_torque_nm;
    tau_ff = human_inverse_dynamics(sc.desired_angle_rad, sc.desired_velocity_rad_s,
                                    sc.desired_acceleration_rad_s2) -
             rig_expected - tau_external;
    tau_human = tau_ff + wp.kp_nm_per_rad * (sc.desired_angle_rad - q0) +
                wp.kd_nm_s_per_rad * (sc.desired_velocity_rad_s - qd0);
  } else switch (wp.mode) {
    case WearerMode::Gait: {
      const GaitReference r = gait_reference(p.gait, t0);
      // Stance load (GaitParams::stance_knee_moment_nm), known to the wearer.
      tau_external = p.gait.stance_knee_moment_nm(r.phase, p.subject.body_mass_kg);
      tau_ff = human_inverse_dynamics(r.angle_rad, r.velocity_rad_s, r.acceleration_rad_s2) -
               tau_external;
      const double feedback = wp.kp_nm_per_rad * (r.angle_rad - q0) +
                              wp.kd_nm_s_per_rad * (r.velocity_rad_s - qd0);
      tau_human = tau_ff + feedback;
      if (wp.electromechanical_delay_s > 0.0) {
        const GaitReference ahead = gait_reference(p.gait, t0 + wp.electromechanical_delay_s);
        emg_demand = human_inverse_dynamics(ahead.angle_rad, ahead.velocity_rad_s,
                                            ahead.acceleration_rad_s2) -
                     p.gait.stance_knee_moment_nm(ahead.phase, p.subject.body_mass_kg) + feedback;
        // The pose the planned drive will act at: the trajectory then, off it as much as now.
        emg_pose_angle = ahead.angle_rad + (q0 - r.angle_rad);
        emg_pose_velocity = ahead.velocity_rad_s + (qd0 - r.velocity_rad_s);
      }
      break;
    }
    case WearerMode::Hold:
      tau_ff = human_inverse_dynamics(wp.hold_angle_rad, 0.0, 0.0);
      tau_human =
          tau_ff + wp.hold_kp_nm_per_rad * (wp.hold_angle_rad - q0) - wp.hold_kd_nm_s_per_rad * qd0;
      break;
    case WearerMode::ConstantTorque:
      tau_human = wp.constant_torque_nm;
      break;
    case WearerMode::Passive:
      break;
  }
  if (!finite(tau_human)) tau_human = 0.0;
  if (std::abs(tau_human) > wp.max_torque_nm) {
    saturated = true;
    tau_human = std::clamp(tau_human, -wp.max_torque_nm, wp.max_torque_nm);
  }
  // The muscles deliver the demand, or what they can of it.
  Drive drive;
  if (p.muscles) {
    drive = muscle_drive(tau_human, q0, qd0, scenario ? sc.contraction : Contraction::None,
                         co_contraction);
    tau_human = drive.torque_nm;
    if (drive.saturated) saturated = true;
  }
  // The drive whose EMG this step shows: the one acting now, or the one planned for later.
  double tau_emg = tau_human;
  Drive emg_drive = drive;
  if (finite(emg_demand)) {
    tau_emg = std::clamp(emg_demand, -wp.max_torque_nm, wp.max_torque_nm);
    if (p.muscles)
      emg_drive = muscle_drive(tau_emg, emg_pose_angle, emg_pose_velocity, Contraction::None,
                               co_contraction);
  }

  w.tau_human = tau_human;
  w.tau_ff = tau_ff;
  w.tau_external = tau_external;
  w.saturated = saturated;

  // 6. Muscle activations of the drive the EMG shows (positive = flexion): extensors VM, VL from
  //    -tau_emg > 0; flexors BF, ST from tau_emg > 0; plus baseline (with PlantParams::muscles:
  //    the excitations solved above).
  const double base = co_contraction;
  const double extension_demand = std::max(0.0, -tau_emg) / wp.max_torque_nm;
  const double flexion_demand = std::max(0.0, tau_emg) / wp.max_torque_nm;
  const double a_ext = p.muscles ? emg_drive.extensor
                                 : std::clamp(base + (1.0 - base) * extension_demand, 0.0, 1.0);
  const double a_flex = p.muscles ? emg_drive.flexor
                                  : std::clamp(base + (1.0 - base) * flexion_demand, 0.0, 1.0);
  w.activation = {a_ext, a_ext, a_flex, a_flex};

  // 7. Raw EMG: unit-RMS band-limited Gaussian noise (2nd-order Butterworth high pass at
  //    band_low_hz then low pass at band_high_hz, fs = 1/dt) times amplitude * activation, plus
  //    white sensor noise. Deterministic given emg.seed (RNG in the state).
  for (std::size_t c = 0; c < static_cast<std::size_t>(kEmgChannels); ++c) {
    const double white = s.normal(s.rng);
    const double band =
        biquad(emg_lowpass_, biquad(emg_highpass_, white, s.emg_filter[c][0]), s.emg_filter[c][1]);
    const double sensor = s.normal(s.rng);
    const double v = p.emg.amplitude_mv[c] * w.activation[c] * band * emg_noise_gain_ +
                     p.emg.sensor_noise_mv * sensor;
    w.emg_raw_mv[c] = static_cast<float>(v);
  }
}

// ---------------------------------------------------------------------------------------------
PlantOutput Plant::step(const PlantInput& input, PlantState& s) const noexcept {
  const PlantParams& p = params_;
  const SeaParams& sea = p.sea;
  const LegParams& lp = p.leg;
  const WearerParams& wp = p.wearer;
  PlantOutput out;

  // 1. Input sanitising: a non-finite reference or an unknown mode is treated as torque off.
  MotorMode mode = input.mode;
  double torque_ref = input.torque_ref_nm;
  if (!finite(torque_ref) || (mode != MotorMode::Off && mode != MotorMode::Torque)) {
    out.input_rejected = true;
    mode = MotorMode::Off;
    torque_ref = 0.0;
  }
  // Elastic torque limit (Karavas Table I, 80 Nm; a VSA's own): the drive never asks for more.
  const double max_spring_torque = max_spring_torque_nm_;
  if (std::abs(torque_ref) > max_spring_torque) {
    out.torque_limited = true;
    torque_ref = std::clamp(torque_ref, -max_spring_torque, max_spring_torque);
  }

  // Stiffness mechanism: advanced over the whole step first (its servo feels no load from the
  // spring in this model), so the sub-steps can follow the set point from sp0 to sp1 and the
  // reference deflection is the one for where the mechanism will be at the end of the step.
  act::MechanismMotorCommand stiffness_cmd{act::MotorCommandMode::Speed, 0.0};
  if (input.stiffness_motor_command_valid) {
    const act::MechanismMotorCommand& c = input.stiffness_motor_command;
    const bool known_mode =
        c.mode == act::MotorCommandMode::Speed || c.mode == act::MotorCommandMode::Position;
    if (known_mode && finite(c.value)) {
      stiffness_cmd = c;
    } else {
      out.stiffness_command_rejected = true;
    }
  }
  act::MechanismMotorState mechanism = s.mechanism;
  if (mechanism_) mechanism_->step(stiffness_cmd, mechanism, p.dt_s);
  const double sp0 = s.mechanism.setpoint;
  const double sp1 = mechanism.setpoint;

  // 2. The wearer (acts once per step, zero-order hold): prepared ahead or made now.
  const ScenarioInput& sc = input.scenario;
  PreparedWearer w;
  if (prepared_for(sc, s))
    w = s.prepared;
  else
    wearer_step(sc, s, w);
  s.prepared.ready = false;
  const bool scenario = valid_scenario(sc);
  const double thigh = scenario ? sc.thigh_angle_rad : lp.thigh_angle_rad;
  const double rig_k = scenario ? sc.rig_stiffness_nm_per_rad : 0.0;
  const double rig_d = scenario ? sc.rig_damping_nm_s_per_rad : 0.0;
  const double rig_eq = scenario ? sc.rig_equilibrium_rad : 0.0;
  const double q0 = s.knee_angle_rad, qd0 = s.knee_velocity_rad_s;
  const double tau_human = w.tau_human, tau_ff = w.tau_ff, tau_external = w.tau_external;
  if (w.saturated) out.human_torque_saturated = true;

  // Reference deflection: inverse of the static spring characteristic (SEA: linear, then the
  // stop; VSA: f(sp1, .) inverted numerically, then the tangent and the stop).
  const double delta_ref = deflection_for_torque_rad(torque_ref, sp1);

  // 3. Sub-stepped mechanics, semi-implicit Euler.
  const double h = p.dt_s / static_cast<double>(p.substeps);
  const double inv_inertia = 1.0 / leg_.total_inertia_kg_m2;
  const double inv_rotor = 1.0 / sea.rotor_inertia_kg_m2;
  double q = q0, qd = qd0, phi = s.motor_angle_rad, phid = s.motor_velocity_rad_s;
  double tau_s = 0.0, tau_m = 0.0;
  bool on_ext = false, on_flex = false, defl_limited = false;
  for (int i = 0; i < p.substeps; ++i) {
    const double delta = phi - q;
    const double delta_rate = phid - qd;
    if (actuator_) {
      // The mechanism's set point at the end of this sub-step, linear over the step.
      const double sp =
          i + 1 == p.substeps ? sp1 : sp0 + (sp1 - sp0) * static_cast<double>(i + 1) / p.substeps;
      tau_s = vsa_spring_torque_nm(sp, delta, delta_rate, defl_limited);
    } else {
      // SEA spring (Karavas eq. 1), with a one-sided stiff stop at max deflection (Table I,
      // 11 deg).
      tau_s = sea.spring_stiffness_nm_per_rad * delta;
      const double excess = std::abs(delta) - sea.max_deflection_rad;
      if (excess > 0.0) {
        defl_limited = true;
        const double sgn = delta > 0.0 ? 1.0 : -1.0;
        tau_s +=
            sgn * stop_torque(excess, sgn * delta_rate, sea.deflection_stop_stiffness_nm_per_rad,
                              sea.deflection_stop_damping_nm_s_per_rad);
      }
    }
    // Joint stops (Chen Sec. II-A), one-sided spring-dampers.
    double tau_stop = 0.0;
    if (q < lp.min_angle_rad) {
      on_ext = true;
      tau_stop += stop_torque(lp.min_angle_rad - q, -qd, lp.stop_stiffness_nm_per_rad,
                              lp.stop_damping_nm_s_per_rad);
    }
    if (q > lp.max_angle_rad) {
      on_flex = true;
      tau_stop -= stop_torque(q - lp.max_angle_rad, qd, lp.stop_stiffness_nm_per_rad,
                              lp.stop_damping_nm_s_per_rad);
    }
    // Leg: I qdd + b qd - m g l_c sin(thigh - q) = tau_human + tau_exo (+ stops + stance load or
    // the scenario's external load + rig) (Chen eq. 17 knee row, thigh still; Karavas eq. 13
    // plus inertia and damping).
    const double tau_gravity =
        leg_.total_first_moment_kg_m * kGravity_m_s2 * std::sin(thigh - q);
    const double tau_rig = -rig_k * (q - rig_eq) - rig_d * qd;
    const double tau_exo = p.exoskeleton_worn ? tau_s : 0.0;
    const double qdd = (tau_human + tau_exo + tau_stop + tau_gravity + tau_external + tau_rig -
                        lp.joint_damping_nm_s_per_rad * qd) *
                       inv_inertia;

    // Motor (joint side). Torque mode: velocity command with joint-velocity feed-forward
    // (Vantilt eq. 13: theta_ff = S qd + K^-1(alpha) dtau/dt) and a proportional correction of the
    // deflection error, the reference deflection being the inverse spring characteristic of the
    // torque reference (Vantilt eqs. 7-9): omega_cmd = qd + k_t K_S (delta_ref - delta). In the
    // linear range of the spring this is exactly omega_cmd = qd + k_t (tau_ref - tau_s); on the
    // deflection stop it keeps the loop gain (and the approach speed) of the linear range instead
    // of multiplying it by the stop stiffness. The first-order velocity loop is realised by the
    // current loop as J dphid/dt = J (omega_cmd - phid) / T_v (+ damping and spring reaction),
    // within the motor torque limit. Off: torque off, the rotor is a reflected inertia with damping
    // driven only by the spring. With a VSA the same law holds with the local stiffness K(s, delta)
    // in place of K_S and k_t = 60 / K (see the constructor): k_t K (delta_ref - delta) is then
    // 60 1/s times the deflection error, ~ k_t (tau_ref - tau_s) near the reference. The spring
    // reaction is fed forward in tau_m, so the rotor's loop does not see the stiffness either.
    tau_m = 0.0;
    if (mode == MotorMode::Torque) {
      double omega_cmd = qd + torque_loop_gain_per_s_ * (delta_ref - delta);
      if (std::abs(omega_cmd) > sea.max_motor_velocity_rad_s) {
        out.motor_velocity_limited = true;
        omega_cmd =
            std::clamp(omega_cmd, -sea.max_motor_velocity_rad_s, sea.max_motor_velocity_rad_s);
      }
      tau_m = sea.rotor_inertia_kg_m2 * (omega_cmd - phid) / sea.velocity_loop_time_constant_s +
              sea.rotor_damping_nm_s_per_rad * phid + tau_s;
      if (std::abs(tau_m) > sea.max_motor_torque_nm) {
        out.motor_torque_limited = true;
        tau_m = std::clamp(tau_m, -sea.max_motor_torque_nm, sea.max_motor_torque_nm);
      }
    }
    const double phidd = (tau_m - sea.rotor_damping_nm_s_per_rad * phid - tau_s) * inv_rotor;

    qd += h * qdd;
    phid += h * phidd;
    q += h * qd;
    phi += h * phid;
  }

  // 4. Commit (guard against a numerical fault: keep the previous state).
  if (!(finite(q) && finite(qd) && finite(phi) && finite(phid))) {
    out.status = StepStatus::NumericalFault;
    q = s.knee_angle_rad;
    qd = s.knee_velocity_rad_s;
    phi = s.motor_angle_rad;
    phid = s.motor_velocity_rad_s;
    mechanism = s.mechanism;
  } else {
    s.knee_angle_rad = q;
    s.knee_velocity_rad_s = qd;
    s.motor_angle_rad = phi;
    s.motor_velocity_rad_s = phid;
    s.mechanism = mechanism;
  }
  s.step_count += 1;
  const double t1 = s.time_s(p.dt_s);

  // 5. Sensors at the end of the step.
  out.time_s = t1;
  out.knee_angle_rad = q;
  out.knee_velocity_rad_s = qd;
  out.motor_angle_rad = phi;
  out.motor_velocity_rad_s = phid;
  out.spring_deflection_rad = phi - q;
  if (actuator_) {
    const double delta = phi - q;
    tau_s = vsa_spring_torque_nm(mechanism.setpoint, delta, phid - qd, defl_limited);
    out.actuator_stiffness_nm_per_rad = spring_stiffness_nm_per_rad(delta, mechanism.setpoint);
    out.mechanism_setpoint = mechanism.setpoint;
    out.mechanism_motor_speed_rad_s = mechanism.motor_speed_rad_s;
    out.mechanism_at_limit = mechanism.at_limit;
  } else {
    // Spring torque at the end state (with the deflection-stop damper, as it acts on the leg).
    const double delta = phi - q;
    double ts = sea.spring_stiffness_nm_per_rad * delta;
    const double excess = std::abs(delta) - sea.max_deflection_rad;
    if (excess > 0.0) {
      defl_limited = true;
      const double sgn = delta > 0.0 ? 1.0 : -1.0;
      ts += sgn * stop_torque(excess, sgn * (phid - qd), sea.deflection_stop_stiffness_nm_per_rad,
                              sea.deflection_stop_damping_nm_s_per_rad);
    }
    tau_s = ts;
    out.actuator_stiffness_nm_per_rad = sea.spring_stiffness_nm_per_rad;
  }
  out.spring_torque_nm = tau_s;
  out.motor_torque_nm = tau_m;
  out.human_torque_nm = tau_human;
  out.feedforward_human_torque_nm = tau_ff;
  out.external_torque_nm = tau_external;
  out.on_extension_stop = on_ext || q < lp.min_angle_rad;
  out.on_flexion_stop = on_flex || q > lp.max_angle_rad;
  out.deflection_limited = defl_limited;
  if (std::abs(tau_s) > max_spring_torque) out.torque_limited = true;
  if (scenario) {
    out.desired_knee_angle_rad = sc.desired_angle_rad;
    out.desired_knee_velocity_rad_s = sc.desired_velocity_rad_s;
    out.rig_torque_nm = -rig_k * (q - rig_eq) - rig_d * qd;
    out.rig_human_torque_nm =
        -(out.rig_torque_nm + tau_s +
          leg_.total_first_moment_kg_m * kGravity_m_s2 * std::sin(thigh - q) + tau_external);
  } else switch (wp.mode) {
    case WearerMode::Gait: {
      const GaitReference r = gait_reference(p.gait, t1);
      out.desired_knee_angle_rad = r.angle_rad;
      out.desired_knee_velocity_rad_s = r.velocity_rad_s;
      out.gait_phase = r.phase;
      break;
    }
    case WearerMode::Hold:
      out.desired_knee_angle_rad = wp.hold_angle_rad;
      break;
    case WearerMode::Passive:
    case WearerMode::ConstantTorque:
      out.desired_knee_angle_rad = q;  // no intended motion
      break;
  }
  if (out.input_rejected) out.status = StepStatus::InputRejected;

  // 6.-7. The step's muscle activations and raw EMG (wearer_step).
  out.activation = w.activation;
  out.emg_raw_mv = w.emg_raw_mv;
  return out;
}

double Plant::muscle_torque_nm(double u_ext, double u_flex, double q, double qd) const noexcept {
  std::array<double, emg::msk::kMaxMuscles> u{};
  u[0] = u[1] = u_ext;
  u[2] = u[3] = u_flex;
  return emg::msk::joint_torque(*params_.muscles, muscle_values_, u, q, qd).torque_nm;
}

// The net torque rises with the flexors' excitation and falls with the extensors', each group's
// share being monotonic in its excitation, so one bracketed root search on the agonists finds the
// demand (Illinois regula falsi: to 1e-6 N m or 1e-9 of the excitation range, typically in 5-10
// evaluations, at most 40).
Plant::Drive Plant::muscle_drive(double demand_nm, double q, double qd, Contraction contraction,
                                 double co_contraction) const noexcept {
  const double base = co_contraction;
  Drive d{base, base, 0.0, false};
  if (contraction != Contraction::None) {
    (contraction == Contraction::Extensors ? d.extensor : d.flexor) = 1.0;
    d.torque_nm = muscle_torque_nm(d.extensor, d.flexor, q, qd);
    return d;
  }
  const double at_rest = muscle_torque_nm(base, base, q, qd);
  const bool flexion = demand_nm >= at_rest;
  auto torque_at = [&](double u) {
    return flexion ? muscle_torque_nm(base, u, q, qd) : muscle_torque_nm(u, base, q, qd);
  };
  double u = base;
  const double at_max = torque_at(1.0);
  if (flexion ? at_max <= demand_nm : at_max >= demand_nm) {
    u = 1.0;
    d.saturated = at_max != demand_nm;
  } else {
    u = emg::msk::detail::illinois_root([&](double x) { return torque_at(x) - demand_nm; }, base,
                                        1.0, at_rest - demand_nm, at_max - demand_nm, 1e-9, 1e-6,
                                        40);
  }
  (flexion ? d.flexor : d.extensor) = u;
  d.torque_nm = torque_at(u);
  return d;
}

}  // namespace exo::sim
