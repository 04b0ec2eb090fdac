// exo::sim — a one-joint knee exoskeleton worn by a simulated leg (shank + foot), stepped at 1 kHz.
//
// Shape (see shared/STYLE.md): constant PlantParams (validated once, every problem listed in
// words) -> constant Plant (LegModel, filter coefficients derived once) + mutable PlantState
// (fixed size: mechanical state, filter delay lines, RNG). Plant::step(input, state) is noexcept,
// allocates nothing and never throws.
//
// Conventions (whole library, the same as exo::emg):
//   * knee angle q: 0 rad = full extension, positive = flexion; range of motion 0..120 deg
//     (Chen Sec. II-A: exoskeleton knee ROM 0 deg (extension) to 120 deg (flexion), with
//     mechanical stops at both ends).
//   * positive torque = flexion torque. An EXTENSION torque is NEGATIVE. Extensors (VM, VL) are
//     activated by negative human torque, flexors (BF, ST) by positive human torque.
//   * thigh assumption: the thigh is held still at a constant angle from the downward vertical,
//     LegParams::thigh_angle_rad (0 = thigh vertical, as in standing/treadmill swing of the
//     shank; pi/2 = seated, thigh horizontal). The shank's angle from the downward vertical is
//     then (thigh_angle - q). Thigh motion during gait (hip flexion/extension) is NOT modelled;
//     ground reaction forces are replaced by a prescribed stance-phase knee moment
//     (GaitParams::stance_knee_moment_nm). The wearer's torque tracks the knee trajectory against
//     gravity, inertia and damping of the shank + foot + exo link, and that stance moment.
//   * spring deflection delta = phi - q (motor angle on the joint side, after gearing, minus knee
//     angle); spring torque on the leg tau_s = K_S * delta (Karavas eq. 1 with the sign of the
//     deflection taken so that a positive deflection pushes the knee into flexion).
//   * actuator: the SEA above (PlantParams::sea, the default) or, with PlantParams::vsa set, one
//     of the variable-stiffness actuators of exo::actuators: tau_s = f(s, delta) =
//     Actuator::torque_from_deflection(s, delta) with s the stiffness mechanism's set point, which
//     a MechanismMotor moves in real time (PlantInput::stiffness_motor_command). The same delta is
//     used as each paper's deflection variable. For the NLVSA that makes f and its stiffness
//     independent of the plate position (Chen eq. 11-12 depend on gamma only; the plate changes
//     which gamma a given crank and knee pose produce, a pose this plant does not model), so there
//     the set point moves but does not change the spring.
//   * EMG channel order is fixed: 0 = VM, 1 = VL (extensors), 2 = BF, 3 = ST (flexors)
//     (muscle names as in seed 002, Table II).
//
// Integration: semi-implicit (symplectic) Euler at PlantParams::substeps sub-steps per step
// (default 10, h = 0.1 ms), so the stiff joint stops (1e5 Nm/rad) and the deflection stop of the
// SEA are resolved (omega*h < 0.1). The wearer's torque and the controller's torque reference are
// held over one step (zero-order hold at 1 kHz); the drive's velocity loop runs every sub-step.
#pragma once

#include <array>
#include <cstdint>
#include <numbers>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "exo/actuators/actuators.hpp"
#include "exo/emg/musculoskeletal.hpp"

namespace exo::sim {

inline constexpr double kGravity_m_s2 = 9.81;
inline constexpr int kEmgChannels = 4;
inline constexpr double kDegToRad = std::numbers::pi / 180.0;

// Channel index of each muscle in PlantOutput::activation / emg_raw_mv.
enum class Muscle : uint8_t { VM = 0, VL = 1, BF = 2, ST = 3 };

// ---------------------------------------------------------------------------------------------
// Anthropometrics
// ---------------------------------------------------------------------------------------------
struct SubjectParams {
  double body_mass_kg = 75.0;
  double height_m = 1.75;
};

// The exoskeleton's shank-side link. Default: Vantilt Table 2, "right lower leg": 1.96 kg, centre
// of mass (0.1826, -0.0067) m w.r.t. the knee joint (the 6.7 mm offset normal to the link is
// neglected), rotational inertia 0.0118 kg m^2 (taken about its centre of mass). Vantilt's links
// were set to L = 0.42 m, close to a 1.75 m subject's shank (0.43 m), so no scaling is applied.
struct ExoSegmentParams {
  double mass_kg = 1.96;
  double com_from_knee_m = 0.1826;
  double inertia_com_kg_m2 = 0.0118;
};

// Constant inertial model of the swinging segment, derived once (Winter, Biomechanics and Motor
// Control of Human Movement, 4th ed., Table 4.1 and Fig. 4.1):
//   shank ("leg", femoral condyles to medial malleolus): mass 0.0465 M, length 0.246 H,
//     centre of mass 0.433 of the length from the knee, radius of gyration 0.302 (about the
//     centre of mass) of the length;
//   foot: mass 0.0145 M, radius of gyration 0.475 (about its centre of mass) of the foot length,
//     foot length taken as 0.152 H (Fig. 4.1; Winter's segment is malleolus to metatarsal II head,
//     shorter, so this slightly over-estimates the foot's own, small, inertia); its centre of mass
//     is placed on the shank axis, half the ankle height (0.039 H, Fig. 4.1) below the ankle,
//     i.e. at 0.246 H + 0.0195 H from the knee (ankle at neutral, anterior offset neglected).
//   Cross-check: Winter's combined "foot and leg" row (0.061 M, centre of mass 0.606 of the leg
//   length, radius of gyration 0.735 about the knee) agrees within 6 %.
// All inertias are about the knee axis unless named *_com_*.
struct LegModel {
  double shank_mass_kg = 0.0;
  double shank_length_m = 0.0;
  double shank_com_from_knee_m = 0.0;
  double shank_inertia_com_kg_m2 = 0.0;
  double foot_mass_kg = 0.0;
  double foot_length_m = 0.0;
  double foot_com_from_knee_m = 0.0;
  double foot_inertia_com_kg_m2 = 0.0;
  ExoSegmentParams exo{};

  // Human shank + foot only (the wearer's internal model of their own leg).
  double human_mass_kg = 0.0;
  double human_first_moment_kg_m = 0.0;  // sum m_i * l_ci (= m * l_c)
  double human_inertia_kg_m2 = 0.0;      // about the knee
  // Human shank + foot + exoskeleton shank link (what the plant integrates).
  double total_mass_kg = 0.0;
  double total_first_moment_kg_m = 0.0;
  double total_inertia_kg_m2 = 0.0;

  double human_com_from_knee_m() const noexcept { return human_first_moment_kg_m / human_mass_kg; }
  double total_com_from_knee_m() const noexcept { return total_first_moment_kg_m / total_mass_kg; }

  static LegModel from_subject(const SubjectParams& subject, const ExoSegmentParams& exo = {});
};

// ---------------------------------------------------------------------------------------------
// Parameters
// ---------------------------------------------------------------------------------------------
struct LegParams {
  double thigh_angle_rad = 0.0;  // thigh from the downward vertical (held still)
  // Passive viscous knee damping b. Chosen (0.2 Nm s/rad, the order of magnitude of pendulum-test
  // estimates of passive knee damping); not given by the seeds.
  double joint_damping_nm_s_per_rad = 0.2;
  double min_angle_rad = 0.0;                // extension stop (Chen Sec. II-A)
  double max_angle_rad = 120.0 * kDegToRad;  // flexion stop (Chen Sec. II-A)
  // Stops: one-sided spring-dampers (only act when penetrated, never pull). 1e5 Nm/rad: 180 Nm
  // (wearer 100 Nm + exo 80 Nm) pushes 0.1 deg into a stop; 400 Nm s/rad ~ critical damping.
  double stop_stiffness_nm_per_rad = 1.0e5;
  double stop_damping_nm_s_per_rad = 400.0;
};

// Series elastic actuator after Karavas Table I (CompAct-RS) with a velocity-controlled drive
// (Vantilt Sec. "Robot dynamics in feedforward": velocity-controlled SEAs, eq. 13).
struct SeaParams {
  double spring_stiffness_nm_per_rad = 200.0;    // K_S, Karavas Table I / Sec. II-A
  double max_deflection_rad = 11.0 * kDegToRad;  // theta_s max, Karavas Table I
  double max_spring_torque_nm = 80.0;            // tau_s max, Karavas Table I
  // Beyond max_deflection the spring bottoms out on a stiff one-sided stop (hard limit).
  double deflection_stop_stiffness_nm_per_rad = 2.0e4;
  double deflection_stop_damping_nm_s_per_rad = 20.0;
  // Drive: omega_cmd = qd + k_t (tau_ref - tau_s) in the linear range of the spring (on the
  // deflection stop the drive works on deflection, see plant.cpp), clamped to
  // +-max_motor_velocity; the motor velocity follows omega_cmd through a first-order loop.
  // k_t = 0.3 rad/(s Nm): K_S * k_t = 60 1/s, a ~10 Hz torque loop, well damped with T_v = 3 ms
  // (zeta = 1 / (2 sqrt(K_S k_t T_v)) = 1.2). Chosen, not from a seed paper (Vantilt's position
  // loop gain was 10 1/s, with velocity feed-forward).
  double torque_gain_rad_s_per_nm = 0.3;
  double velocity_loop_time_constant_s = 0.003;
  // Joint-side speed limit: Karavas's harmonic drive CSD-25 (100:1) is rated for about 7500 r/min
  // at its input (Harmonic Drive catalogue value, not in the paper) -> 7.85 rad/s at the joint;
  // 7.5 rad/s taken. Above the knee's peak gait velocity (about 2.3 rad/s at 1 km/h and 5.5 rad/s
  // at 4.5 km/h in this model).
  double max_motor_velocity_rad_s = 7.5;
  double max_motor_torque_nm = 153.0;  // 1.53 Nm motor torque (Karavas Table I) * 100:1 (Sec. II-A)
  // Rotor + gear reflected to the joint side (J_rotor * N^2). Chosen: a ~3e-6 kg m^2 rotor and
  // wave generator through 100:1 gives 0.03 kg m^2 (not given by the seeds). In MotorMode::Off the
  // rotor is driven only by the spring (torque off, backdrivable): with 0.6 Nm s/rad of reflected
  // viscous friction a wearer swinging at 2 rad/s feels about 1.2 Nm of drag, and a loaded spring
  // unloads with a time constant 2 J / b = 0.1 s.
  double rotor_inertia_kg_m2 = 0.03;
  double rotor_damping_nm_s_per_rad = 0.6;
};

// A variable-stiffness actuator in place of the SEA's spring. The drive (velocity loop, speed
// and torque limits, rotor) and the deflection stop stay PlantParams::sea's: the papers give no
// usable drive data for the NLVSA and the RVSA, the CompAct-RS's is the SEA's (Karavas Table I),
// and the MACCEPA's (2.93 rad/s at the joint, Vantilt) could not follow gait at the speeds the
// SEA is sized for; one drive for all also makes the springs the only difference between runs.
// The MACCEPA's own drive still bounds its elastic torque (Actuator::max_torque_nm, 15 Nm).
struct VsaParams {
  exo::actuators::ActuatorParams actuator{};
  // Mechanism set point at initial_state() (mechanism units, within the actuator's
  // setpoint_range()); nullopt = the travel minimum, the mechanism's home.
  std::optional<double> initial_setpoint{};
};

enum class WearerMode : uint8_t {
  Gait = 0,            // track the periodic gait trajectory (feed-forward + PD)
  Passive = 1,         // no muscle torque
  ConstantTorque = 2,  // constant muscle torque WearerParams::constant_torque_nm
  Hold = 3,            // hold WearerParams::hold_angle_rad (gravity feed-forward + stiff PD)
};

// The wearer: tau_human = inverse dynamics of the desired trajectory with the wearer's own leg
// model (NOT including the exoskeleton) + PD feedback; saturates at +-max_torque_nm.
// kp/kd chosen: with the exo off the knee tracks the gait trajectory with ~1 deg RMS error.
// Hold gains: a wearer bracing the knee (kp 2000 Nm/rad, zeta ~0.9 with the leg's inertia).
struct WearerParams {
  WearerMode mode = WearerMode::Gait;
  double kp_nm_per_rad = 80.0;
  double kd_nm_s_per_rad = 6.0;
  double max_torque_nm = 100.0;  // Karavas Sec. II-B: ~100 Nm peak knee torque
  double constant_torque_nm = 0.0;
  double hold_angle_rad = 45.0 * kDegToRad;
  double hold_kp_nm_per_rad = 2000.0;
  double hold_kd_nm_s_per_rad = 60.0;
  // Electromechanical delay: the EMG shows the muscles' excitation this long before the torque
  // it makes acts on the knee (Chen Sec. VI: "the physiological lower limb electromechanical
  // delay (55.5 ms)"). In Gait mode the wearer's drive is planned ahead: the torque acting now is
  // the feed-forward of the trajectory now plus the PD on the error now, and the EMG now is that
  // of the drive which acts electromechanical_delay_s later, the feed-forward of the trajectory
  // then plus the same PD. The PD stands for the leg's impedance around the planned motion
  // (muscle stiffness, short-latency reflexes) and is not delayed: a 55 ms delay in a PD of
  // these gains makes the leg oscillate. With a protocol (ScenarioInput), whose trajectory the
  // wearer does not know ahead, and in the other modes, EMG and torque are simultaneous.
  // 0 = simultaneous in every mode.
  double electromechanical_delay_s = 0.0555;
};

// Treadmill gait. The knee trajectory is a 6-harmonic Fourier series fitted (least squares, 0.3 deg
// RMS) to a normal adult knee flexion curve (stance flexion peak ~19 deg at 15 % of the cycle,
// swing peak ~63 deg at ~74 %, near extension ~5 deg at heel strike and mid-late stance; shape
// as in Winter's normal-cadence data and Perry's gait curves), scaled by amplitude_scale().
struct GaitParams {
  double speed_kmh = 1.0;
  // Stride duration T = reference_cycle_duration_s * sqrt(reference_speed_kmh / speed_kmh)
  // (stride length growing with sqrt(speed)); 1 km/h -> 2.42 s, 2 km/h -> 1.71 s. Seed 000 (Chen)
  // walks at 1 and 2 km/h but does not state cycle durations. >0 overrides the formula.
  double reference_speed_kmh = 4.5;
  double reference_cycle_duration_s = 1.14;  // natural cadence ~105 steps/min (Winter)
  double cycle_duration_override_s = 0.0;
  double cycle_duration_s() const noexcept;
  // Amplitude factor: 0.9 + 0.025 * speed_kmh, clamped to [0.85, 1.05]: 0.925 at 1 km/h (swing
  // peak 58 deg, stance 17.6 deg), 0.95 at 2 km/h (swing peak 59.7 deg; Chen Sec. VI reports a
  // 59 deg reference swing peak at 2 km/h).
  double amplitude_scale() const noexcept;
  // Stance load: the shank is not in contact with anything in this model, so without it the
  // knee torque of gait would be a flexion torque all cycle long (holding the shank against
  // gravity) and the extensors would stay silent. An external knee moment stands in for the
  // ground reaction during stance: a flexing moment in loading response (~12 % of the cycle) and
  // an extending one in terminal stance (~45 %), as Gaussian bumps, in Nm per kg body mass at
  // reference_speed_kmh, scaled by min(1, speed / reference_speed) (slow walking loads the knee
  // less). Magnitudes of the order of the normal knee moment in stance (Winter's normal-gait data:
  // extensor moment ~0.5 Nm/kg in loading response, flexor moment ~0.2 Nm/kg late in stance).
  // The wearer knows this load (it is in their feed-forward). 0 disables it.
  double loading_response_moment_nm_per_kg = 0.5;
  double terminal_stance_moment_nm_per_kg = 0.2;
  // External knee moment (flexion positive) at a gait phase, for a subject of body_mass_kg.
  double stance_knee_moment_nm(double phase, double body_mass_kg) const noexcept;
};

struct EmgSynthParams {
  std::array<double, kEmgChannels> amplitude_mv{1.0, 1.0, 1.0, 1.0};  // RMS at activation 1
  double sensor_noise_mv = 0.01;  // additive white sensor noise (standard deviation)
  double band_low_hz = 20.0;      // 2nd-order Butterworth high pass
  double band_high_hz = 450.0;    // 2nd-order Butterworth low pass (< fs/2)
  double co_contraction = 0.05;   // activation baseline of every muscle
  uint64_t seed = 1;
};

struct PlantParams {
  SubjectParams subject{};
  // The wearer's own muscles: a Hill-type model of exo::emg::msk (the family emg-inference
  // estimates with), muscles in the EMG channel order (vm, vl, bf, st), typically a simulated
  // subject's (subjects.hpp). With it the wearer's torque demand becomes one excitation per
  // group (co_contraction on the antagonists, the agonists' solved on this model at the current
  // angle and velocity), the torque on the leg is what the model gives for them, and the EMG is
  // synthesised from the excitations (RMS amplitude_mv at excitation 1). Without it (nullopt)
  // the activations are the linear torque map of step 6 in plant.cpp.
  std::optional<exo::emg::msk::MusculoskeletalParams> muscles{};
  ExoSegmentParams exo_segment{};
  LegParams leg{};
  SeaParams sea{};
  std::optional<VsaParams> vsa{};  // nullopt = the SEA's linear spring
  // false: the baseline without the exoskeleton (Zhu Sec. IV-B): its spring does not act on the
  // leg (the actuator runs unattached) and exo_segment should be zero (sim_config does both).
  bool exoskeleton_worn = true;
  WearerParams wearer{};
  GaitParams gait{};
  EmgSynthParams emg{};
  double dt_s = 1e-3;  // step period; the EMG sample rate is 1/dt_s
  int substeps = 10;   // integration sub-steps per step
};

// Every problem with the parameters, in words; empty = usable.
std::vector<std::string> validate(const PlantParams& params);

// ---------------------------------------------------------------------------------------------
// Step interface
// ---------------------------------------------------------------------------------------------
enum class MotorMode : uint8_t { Off = 0, Torque = 1 };

// A protocol's instructions to the wearer and its apparatus for one step (protocols.hpp), in
// place of WearerParams::mode while active: posture, intended motion, a rig spring on the shank
// (Zhu Fig. 7(a): the knee strapped in series with a tension spring and a tension sensor), or a
// maximal voluntary contraction of one group against it.
enum class Contraction : uint8_t { None = 0, Extensors = 1, Flexors = 2 };
struct ScenarioInput {
  bool active = false;
  double thigh_angle_rad = 0.0;  // replaces LegParams::thigh_angle_rad (0 standing, pi/2 seated)
  double desired_angle_rad = 0.0;
  double desired_velocity_rad_s = 0.0;
  double desired_acceleration_rad_s2 = 0.0;
  // Rig torque on the knee: -k (q - q_eq) - d qd (flexion positive). The wearer knows it (it is in
  // their feed-forward, as the stance load is in gait). 0 = no rig.
  double rig_stiffness_nm_per_rad = 0.0;
  double rig_equilibrium_rad = 0.0;
  double rig_damping_nm_s_per_rad = 0.0;
  // Excitation 1 on one group, co_contraction on the other (needs PlantParams::muscles).
  Contraction contraction = Contraction::None;
  // An external torque on the knee (flexion positive), beside the rig's: e.g. the share of the
  // body weight the knee carries while standing up (StandUpProtocol). Held over the step; the
  // wearer knows it (it is in their feed-forward, as the rig torque is). 0 = none.
  double external_torque_nm = 0.0;
  // > 0: the antagonists' excitation (the co-contraction level) this step, in place of
  // EmgSynthParams::co_contraction, clamped to at most 1 (e.g. a wearer stiffening the knee while
  // rising, Karavas Sec. V-B, Fig. 9). Also the baseline of the linear activation map without
  // PlantParams::muscles. <= 0 = the plant's own EmgSynthParams::co_contraction.
  double co_contraction = 0.0;

  bool operator==(const ScenarioInput&) const = default;
};

struct PlantInput {
  MotorMode mode = MotorMode::Off;
  double torque_ref_nm = 0.0;  // desired spring (exo) torque on the knee, flexion positive
  // Stiffness-mechanism motor of a VSA (ignored with the SEA). Speed mode: motor rad/s;
  // Position mode: target set point. Not valid = no command this step = stop (speed 0 through
  // the motor's speed loop); so is a valid command with a non-finite value or an unknown mode,
  // which also sets PlantOutput::stiffness_command_rejected.
  exo::actuators::MechanismMotorCommand stiffness_motor_command{};
  bool stiffness_motor_command_valid = false;
  ScenarioInput scenario{};
};

enum class StepStatus : uint8_t {
  Ok = 0,
  InputRejected = 1,   // non-finite torque_ref or unknown mode: treated as Off with 0 Nm
  NumericalFault = 2,  // the integration produced a non-finite value: state kept from before
};

struct PlantOutput {
  double time_s = 0.0;  // time at the end of the step
  double knee_angle_rad = 0.0;
  double knee_velocity_rad_s = 0.0;
  double motor_angle_rad = 0.0;  // joint side
  double motor_velocity_rad_s = 0.0;
  double spring_deflection_rad = 0.0;  // phi - q
  double spring_torque_nm = 0.0;       // torque of the SEA on the knee (incl. deflection stop)
  double motor_torque_nm = 0.0;        // joint side, last sub-step
  double human_torque_nm = 0.0;        // wearer's muscle torque applied during the step
  double feedforward_human_torque_nm = 0.0;  // its feed-forward part (Gait: inverse dynamics of
  // the desired trajectory minus the stance load; Hold: gravity at the hold angle; with a
  // scenario: the protocol motion's inverse dynamics minus the rig's and the external torque;
  // else 0)
  // External load on the knee, flexion positive: the stance load (Gait mode) or
  // ScenarioInput::external_torque_nm (with a scenario); 0 otherwise.
  double external_torque_nm = 0.0;
  double desired_knee_angle_rad = 0.0;  // wearer's intended angle at time_s
  double desired_knee_velocity_rad_s = 0.0;
  double gait_phase = 0.0;                        // [0, 1) in Gait mode, 0 otherwise
  // [0, 1], channel order VM, VL, BF, ST (with PlantParams::muscles: the excitation u)
  std::array<double, kEmgChannels> activation{};
  std::array<float, kEmgChannels> emg_raw_mv{};
  bool on_flexion_stop = false;
  bool on_extension_stop = false;
  bool deflection_limited = false;      // |delta| reached max_deflection (on the spring's stop)
  bool torque_limited = false;          // |tau_ref| or |tau_s| beyond max_spring_torque
  bool motor_velocity_limited = false;  // omega_cmd clamped
  bool motor_torque_limited = false;    // motor torque clamped
  bool human_torque_saturated = false;  // demand beyond max_torque_nm or the muscles' capacity
  bool input_rejected = false;
  // With ScenarioInput::active: the rig's torque on the knee at the end state, and its reading of
  // the wearer's torque as Karavas eq. 13 computes it, tau_rig-side minus everything else known:
  // -(tau_rig + tau_spring + tau_gravity + tau_external) (the quasi-static balance; inertia and
  // damping are what it misses, Karavas: "negligible" at the protocol's low speed; tau_external
  // is ScenarioInput::external_torque_nm, 0 in the calibration protocol). 0 otherwise.
  double rig_torque_nm = 0.0;
  double rig_human_torque_nm = 0.0;
  // Stiffness: d tau_s / d delta of the actuator's spring at the end state, without the
  // deflection stop (SEA: K_S; VSA: Actuator::stiffness_from_setpoint(mechanism_setpoint, delta)
  // with delta clamped to +-max_deflection_rad).
  double actuator_stiffness_nm_per_rad = 0.0;
  double mechanism_setpoint = 0.0;           // VSA: measured set point, mechanism units; SEA: 0
  double mechanism_motor_speed_rad_s = 0.0;  // VSA stiffness motor; SEA: 0
  bool mechanism_at_limit = false;           // the set point is on a travel stop
  // A valid stiffness command with a non-finite value or an unknown mode (the motor stopped);
  // does not change status, the torque loop ran as commanded.
  bool stiffness_command_rejected = false;
  StepStatus status = StepStatus::Ok;
};

struct BiquadState {
  double z1 = 0.0, z2 = 0.0;
};

// The wearer's part of one step (Plant::prepare_wearer): their torque on the knee and the EMG of
// the step, for step `step` under `scenario`.
struct PreparedWearer {
  bool ready = false;
  uint64_t step = 0;
  ScenarioInput scenario{};
  double tau_human = 0.0, tau_ff = 0.0, tau_external = 0.0;
  bool saturated = false;
  std::array<double, kEmgChannels> activation{};
  std::array<float, kEmgChannels> emg_raw_mv{};
};

// Everything mutable. Copyable; fixed size.
struct PlantState {
  uint64_t step_count = 0;
  double knee_angle_rad = 0.0;
  double knee_velocity_rad_s = 0.0;
  double motor_angle_rad = 0.0;
  double motor_velocity_rad_s = 0.0;
  exo::actuators::MechanismMotorState mechanism{};  // VSA stiffness mechanism; unused with the SEA
  std::array<std::array<BiquadState, 2>, kEmgChannels> emg_filter{};  // high pass, low pass
  PreparedWearer prepared{};  // the next step's wearer, when made ahead
  std::mt19937_64 rng{};
  std::normal_distribution<double> normal{0.0, 1.0};
  double time_s(double dt_s) const noexcept { return static_cast<double>(step_count) * dt_s; }
};

// Wearer's intended knee motion at time t.
struct GaitReference {
  double angle_rad = 0.0;
  double velocity_rad_s = 0.0;
  double acceleration_rad_s2 = 0.0;
  double phase = 0.0;  // [0, 1)
};
GaitReference gait_reference(const GaitParams& gait, double time_s) noexcept;

struct BiquadCoefficients {
  double b0 = 1.0, b1 = 0.0, b2 = 0.0, a1 = 0.0, a2 = 0.0;
};

class Plant {
 public:
  // Throws std::invalid_argument listing every problem if validate(params) is not empty.
  explicit Plant(const PlantParams& params);

  // Gait: leg on the trajectory at t = 0 (angle and velocity), motor at the knee (no deflection).
  // Hold: at rest at the hold angle. Passive / ConstantTorque: at rest at the gait start angle.
  // A VSA's mechanism rests at VsaParams::initial_setpoint.
  PlantState initial_state() const;
  // At the given knee angle and velocity, motor at the knee (no spring deflection).
  PlantState initial_state_at(double knee_angle_rad, double knee_velocity_rad_s = 0.0) const;

  PlantOutput step(const PlantInput& input, PlantState& state) const noexcept;

  // The wearer's part of the next step (their torque and the step's EMG), made before the step:
  // it depends on the state and the protocol's input, never on the actuator command, so a
  // lock-step loop can publish the step's EMG while the command is still being computed. The
  // next step() with the same scenario uses it (and gives exactly what it would have given
  // without); with another scenario step() makes its own. Idempotent until that step.
  const PreparedWearer& prepare_wearer(const ScenarioInput& scenario, PlantState& state) const noexcept;

  const PlantParams& params() const noexcept { return params_; }
  const LegModel& leg_model() const noexcept { return leg_; }

  // The variable-stiffness actuator and its stiffness motor; nullptr with the SEA.
  const exo::actuators::Actuator* actuator() const noexcept {
    return actuator_ ? &*actuator_ : nullptr;
  }
  const exo::actuators::MechanismMotor* mechanism_motor() const noexcept {
    return mechanism_ ? &*mechanism_ : nullptr;
  }
  // Elastic torque limit: SeaParams::max_spring_torque_nm or Actuator::max_torque_nm().
  double max_spring_torque_nm() const noexcept { return max_spring_torque_nm_; }

  // Mechanical energy (J) of leg + exo link + rotor: kinetic energy, gravity potential energy
  // (zero with the shank horizontal), elastic energy of the actuator's spring (at the state's
  // mechanism set point) and of every stop. Not conserved while the stiffness motor moves: it
  // works on a deflected spring.
  double mechanical_energy_j(const PlantState& state) const noexcept;
  // Torque of gravity on the knee (flexion positive) for the whole segment (human + exo link).
  double gravity_torque_nm(double knee_angle_rad) const noexcept;
  // Spring torque for a given deflection at zero deflection rate (incl. the deflection stop).
  // The one-argument form takes a VSA at its initial set point.
  double spring_torque_nm(double deflection_rad) const noexcept;
  double spring_torque_nm(double deflection_rad, double setpoint) const noexcept;
  // The inverse of spring_torque_nm at a set point (the torque loop's reference deflection).
  double deflection_for_torque_rad(double torque_nm, double setpoint) const noexcept;
  // Local stiffness of the spring, without the deflection stop (as actuator_stiffness_nm_per_rad).
  double spring_stiffness_nm_per_rad(double deflection_rad, double setpoint) const noexcept;
  // Elastic energy of the spring and the deflection stop at a deflection and set point, J.
  double spring_energy_j(double deflection_rad, double setpoint) const noexcept;

 private:
  void wearer_step(const ScenarioInput& scenario, PlantState& state, PreparedWearer& out) const noexcept;
  static bool valid_scenario(const ScenarioInput& scenario) noexcept;
  // state.prepared is the wearer of the state's next step under this scenario.
  static bool prepared_for(const ScenarioInput& scenario, const PlantState& state) noexcept;
  // Spring torque including the stop's damper; sets on_stop beyond max deflection.
  double vsa_spring_torque_nm(double setpoint, double deflection_rad, double deflection_rate,
                              bool& on_stop) const noexcept;

  // Excitations (extensors, flexors) for the wearer's torque demand on their muscles (>= the
  // co-contraction level, <= 1) and the torque they give; saturated when 1 cannot deliver it.
  struct Drive {
    double extensor = 0.0, flexor = 0.0, torque_nm = 0.0;
    bool saturated = false;
  };
  // co_contraction: the antagonists' excitation (EmgSynthParams::co_contraction or the
  // scenario's ScenarioInput::co_contraction).
  Drive muscle_drive(double demand_nm, double q, double qd, Contraction contraction,
                     double co_contraction) const noexcept;
  double muscle_torque_nm(double u_ext, double u_flex, double q, double qd) const noexcept;

  PlantParams params_;
  LegModel leg_;
  exo::emg::msk::ModelValues<double> muscle_values_{};
  std::optional<exo::actuators::Actuator> actuator_{};
  std::optional<exo::actuators::MechanismMotor> mechanism_{};
  double vsa_initial_setpoint_ = 0.0;
  double vsa_max_deflection_rad_ = 0.0;
  double max_spring_torque_nm_ = 0.0;
  // Torque loop gain on the deflection error, k_t K (1/s), the same for every actuator.
  double torque_loop_gain_per_s_ = 0.0;
  BiquadCoefficients emg_highpass_{};
  BiquadCoefficients emg_lowpass_{};
  double emg_noise_gain_ = 1.0;  // 1 / RMS of the band-pass output for unit white noise
};

}  // namespace exo::sim
