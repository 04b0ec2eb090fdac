// exo-sim: the simulated knee exoskeleton with its wearer, behind the same device node a
// hardware gateway uses. A thin process around exo::sim::Plant. With a variable-stiffness
// actuator its stiffness motor follows the planner's set points (exo/stiffness_setpoint) and the
// statistics compare the stiffness achieved with the reference, per gait cycle. With a scenario
// (calibration, stand-up) the wearer follows its protocol from its initial pose and the device
// finishes at its end.
#include <array>
#include <atomic>
#include <cmath>
#include <cstring>
#include <iostream>
#include <limits>
#include <memory>

#include "exo/device/device_node.hpp"
#include "exo/runtime/log.hpp"
#include "exo/sim/plant.hpp"
#include "exo/sim/scenarios.hpp"
#include "sim_config.hpp"

namespace {

// RMS of a signal over each complete gait cycle (a cycle ends where the phase wraps; the part
// before the first wrap is not a whole cycle), in a preallocated table: the loop allocates nothing.
class PerCycleRms {
 public:
  void add(double phase, double value) noexcept {
    if (phase < last_phase_ && n_ > 0) {
      if (in_cycle_ && count_ < rms_.size()) rms_[count_] = std::sqrt(sq_ / static_cast<double>(n_));
      if (in_cycle_) ++count_;
      in_cycle_ = true;
      sq_ = 0.0;
      n_ = 0;
    }
    last_phase_ = phase;
    sq_ += value * value;
    ++n_;
  }
  size_t cycles() const noexcept { return count_; }
  nlohmann::json json() const {
    nlohmann::json a = nlohmann::json::array();
    for (size_t i = 0; i < count_ && i < rms_.size(); ++i) a.push_back(rms_[i]);
    return a;
  }

 private:
  double last_phase_ = 0.0, sq_ = 0.0;
  uint64_t n_ = 0;
  bool in_cycle_ = false;
  std::array<double, 4096> rms_{};
  size_t count_ = 0;
};

class SimDevice final : public exo::device::Device {
 public:
  SimDevice(const exo::simcfg::SimConfig& cfg)
      : plant_(cfg.plant), state_(plant_.initial_state()), fault_(cfg.fault),
        stop_after_steps_(cfg.stop_after_s > 0 ? static_cast<uint64_t>(std::llround(cfg.stop_after_s / cfg.plant.dt_s)) : 0) {
    if (plant_.actuator()) exo::rt::set_string(actuator_name_, std::string(plant_.actuator()->name()));
    // One protocol member for every scenario (exo::sim::Protocol); laid out here, at start-up.
    if (cfg.calibration)
      protocol_ = std::make_unique<const exo::sim::CalibrationProtocol>(*cfg.calibration);
    if (cfg.stand_up) protocol_ = std::make_unique<const exo::sim::StandUpProtocol>(*cfg.stand_up);
    if (protocol_) state_ = plant_.initial_state_at(protocol_->initial_knee_angle_rad());
  }

  bool finished() const noexcept override {
    return protocol_done_.load(std::memory_order_relaxed) || (stop_after_steps_ && steps_ >= stop_after_steps_);
  }

  void cycle(const exo::device::Command& c, exo_JointState& j, exo_EmgFrame& e) noexcept override {
    exo::sim::PlantInput in;
    in.mode = c.motor_on ? exo::sim::MotorMode::Torque : exo::sim::MotorMode::Off;
    in.torque_ref_nm = c.torque_ref_nm;
    const exo::actuators::Actuator* actuator = plant_.actuator();
    const bool for_us = c.have_stiffness && actuator != nullptr &&
                        std::strncmp(c.stiffness.actuator, actuator_name_, sizeof actuator_name_) == 0;
    if (c.have_stiffness && !for_us) {
      ++setpoints_for_another_actuator_;
      foreign_setpoints_.store(setpoints_for_another_actuator_, std::memory_order_relaxed);
    }
    if (for_us) {
      in.stiffness_motor_command = {exo::actuators::MotorCommandMode::Speed, c.stiffness.stiffness_motor_command};
      in.stiffness_motor_command_valid = true;
    }
    uint32_t marker = 0;
    if (protocol_) {
      const exo::sim::ProtocolSample ps = protocol_->at(state_.time_s(plant_.params().dt_s));
      in.scenario = ps.scenario;
      marker = ps.marker;
      if (marker != 0 && marker != last_marker_) trials_started_.fetch_add(1, std::memory_order_relaxed);
      last_marker_ = marker;
      progress_permille_.store(static_cast<int>(ps.progress * 1000.0), std::memory_order_relaxed);
      if (ps.done) protocol_done_.store(true, std::memory_order_relaxed);
    }
    const exo::sim::PlantOutput o = plant_.step(in, state_);
    j.marker = marker;
    j.torque_sensor_nm = o.rig_human_torque_nm;
    if (for_us) track_stiffness(c.stiffness.stiffness_ref_nm_per_rad, o);
    j.knee_angle_rad = o.knee_angle_rad;
    j.knee_velocity_rad_s = o.knee_velocity_rad_s;
    j.motor_angle_rad = o.motor_angle_rad;
    j.motor_velocity_rad_s = o.motor_velocity_rad_s;
    j.spring_deflection_rad = o.spring_deflection_rad;
    j.spring_torque_nm = o.spring_torque_nm;
    j.actuator_stiffness_nm_per_rad = o.actuator_stiffness_nm_per_rad;
    j.mechanism_position = o.mechanism_setpoint;
    j.desired_knee_angle_rad = o.desired_knee_angle_rad;
    j.gait_phase = o.gait_phase;
    j.true_human_torque_nm = o.human_torque_nm;
    j.flags = (o.on_flexion_stop ? exo_kJointOnFlexionStop : 0u) |
              (o.on_extension_stop ? exo_kJointOnExtensionStop : 0u) |
              (o.deflection_limited ? exo_kJointDeflectionLimited : 0u) |
              (o.torque_limited ? exo_kJointTorqueLimited : 0u);
    copy_emg(o.emg_raw_mv, e);
    human_torque_sq_ += o.human_torque_nm * o.human_torque_nm;
    if (!protocol_) human_torque_cycles_.add(o.gait_phase, o.human_torque_nm);
    ++steps_;
    // Fault injection for the tests: one corrupted sample at the chosen cycle.
    if (fault_.cycle != 0 && state_.step_count == fault_.cycle) {
      switch (fault_.kind) {
        case exo::simcfg::FaultKind::NanAngle: j.knee_angle_rad = std::numeric_limits<double>::quiet_NaN(); break;
        case exo::simcfg::FaultKind::InfVelocity: j.knee_velocity_rad_s = std::numeric_limits<double>::infinity(); break;
        case exo::simcfg::FaultKind::AngleOutOfRange: j.knee_angle_rad = 3.5; break;  // ~200 deg
        case exo::simcfg::FaultKind::NanEmg: e.raw_mv[0] = std::numeric_limits<float>::quiet_NaN(); break;
        case exo::simcfg::FaultKind::None: break;
      }
    }
  }
  bool next_emg(exo_EmgFrame& e) noexcept override {
    if (finished()) return false;
    exo::sim::ScenarioInput scenario;
    if (protocol_) scenario = protocol_->at(state_.time_s(plant_.params().dt_s)).scenario;
    copy_emg(plant_.prepare_wearer(scenario, state_).emg_raw_mv, e);
    // The fault of the step this EMG belongs to (cycle() corrupts its own copy, not sent then).
    if (fault_.kind == exo::simcfg::FaultKind::NanEmg && fault_.cycle != 0 && state_.step_count + 1 == fault_.cycle)
      e.raw_mv[0] = std::numeric_limits<float>::quiet_NaN();
    return true;
  }

  static void copy_emg(const std::array<float, exo::sim::kEmgChannels>& raw, exo_EmgFrame& e) noexcept {
    for (int i = 0; i < exo::sim::kEmgChannels; ++i) e.raw_mv[i] = raw[static_cast<size_t>(i)];
    e.channel_count = exo::sim::kEmgChannels;
  }

  double human_torque_rms_nm() const {
    return steps_ ? std::sqrt(human_torque_sq_ / static_cast<double>(steps_)) : 0.0;
  }
  // The wearer's true muscle torque, RMS over each complete gait cycle (Zhu eq. 23 per cycle).
  nlohmann::json human_torque_per_cycle() const { return human_torque_cycles_.json(); }

  // For the heartbeat's detail (its thread formats it): set points this actuator cannot apply.
  std::string detail() const {
    std::string d;
    if (protocol_)
      d = std::string(protocol_->name()) +
          " protocol: " + std::to_string(progress_permille_.load(std::memory_order_relaxed) / 10) +
          " %, trial " + std::to_string(trials_started_.load(std::memory_order_relaxed)) + "/" +
          std::to_string(protocol_->trial_count()) +
          (protocol_done_.load(std::memory_order_relaxed) ? " (done)" : "");
    const uint64_t n = foreign_setpoints_.load(std::memory_order_relaxed);
    if (n == 0) return d;
    return (d.empty() ? d : d + "; ") + std::to_string(n) + " stiffness set points for another actuator ignored (this is " +
           (plant_.actuator() ? std::string(plant_.actuator()->name()) : std::string("sea")) + ")";
  }
  nlohmann::json protocol_stats() const {
    if (!protocol_) return nullptr;
    return {{"name", std::string(protocol_->name())},
            {"duration_s", protocol_->duration_s()},
            {"trials", protocol_->trial_count()},
            {"trials_started", trials_started_.load()},
            {"completed", protocol_done_.load()}};
  }

  nlohmann::json stiffness_stats() const {
    if (!plant_.actuator()) return {{"actuator", "sea"}, {"stiffness_nm_per_rad", plant_.params().sea.spring_stiffness_nm_per_rad}};
    const auto range = plant_.actuator()->stiffness_range();
    return {{"actuator", plant_.actuator()->name()},
            {"range_nm_per_rad", {range.min_nm_per_rad, range.max_nm_per_rad}},
            {"setpoints_applied", tracked_},
            {"setpoints_for_another_actuator", setpoints_for_another_actuator_},
            {"tracking_rmse_nm_per_rad", tracked_ ? std::sqrt(sq_sum_ / static_cast<double>(tracked_)) : 0.0},
            {"reference_mean_nm_per_rad", tracked_ ? ref_sum_ / static_cast<double>(tracked_) : 0.0},
            {"achieved_mean_nm_per_rad", tracked_ ? achieved_sum_ / static_cast<double>(tracked_) : 0.0},
            {"gait_cycle_rmse_nm_per_rad", stiffness_cycles_.json()},
            {"gait_cycles", stiffness_cycles_.cycles()},
            {"mechanism_at_limit_samples", at_limit_}};
  }

 private:
  // Reference vs achieved stiffness, over the run and per complete gait cycle (the phase wraps).
  void track_stiffness(double reference, const exo::sim::PlantOutput& o) noexcept {
    if (!std::isfinite(reference)) return;
    const double err = reference - o.actuator_stiffness_nm_per_rad;
    ++tracked_;
    sq_sum_ += err * err;
    ref_sum_ += reference;
    achieved_sum_ += o.actuator_stiffness_nm_per_rad;
    if (o.mechanism_at_limit) ++at_limit_;
    stiffness_cycles_.add(o.gait_phase, err);
  }

  exo::sim::Plant plant_;
  exo::sim::PlantState state_;
  exo::simcfg::FaultInjection fault_;
  uint64_t stop_after_steps_ = 0;
  std::unique_ptr<const exo::sim::Protocol> protocol_;  // scenario=calibration|stand-up, else null
  uint32_t last_marker_ = 0;
  std::atomic<int> trials_started_{0}, progress_permille_{0};
  std::atomic<bool> protocol_done_{false};
  double human_torque_sq_ = 0.0;
  uint64_t steps_ = 0;
  char actuator_name_[16] = {};
  std::atomic<uint64_t> foreign_setpoints_{0};
  uint64_t setpoints_for_another_actuator_ = 0, tracked_ = 0, at_limit_ = 0;
  double sq_sum_ = 0.0, ref_sum_ = 0.0, achieved_sum_ = 0.0;
  PerCycleRms stiffness_cycles_, human_torque_cycles_;
};

}  // namespace

int main(int argc, char** argv) {
  exo::rt::ServiceCommandLine cli("exo-sim: simulated knee exoskeleton and wearer (the loop's clock)");
  if (const int code = cli.parse(argc, argv, "exo-sim"); code >= 0) return code;
  const auto& common = cli.common;
  std::vector<std::string> errors;
  const auto cfg = exo::simcfg::from_params(common.params, errors);
  if (!cfg) return exo::rt::report_config_errors(common.name, errors);
  if (cli.check_only) return 0;
  try {
    exo::rt::Service::install_signal_handlers();
    exo::rt::Service svc("exo-sim", common);
    SimDevice device(*cfg);
    svc.set_detail_provider([&device] { return device.detail(); });
    nlohmann::json stats = exo::device::run_device_node(svc, device, cfg->node);
    svc.set_detail_provider(nullptr);
    stats["human_torque_rms_nm"] = device.human_torque_rms_nm();
    stats["human_torque_rms_per_gait_cycle_nm"] = device.human_torque_per_cycle();
    stats["body_mass_kg"] = cfg->plant.subject.body_mass_kg;
    stats["exoskeleton_worn"] = cfg->plant.exoskeleton_worn;
    stats["stiffness"] = device.stiffness_stats();
    stats["subject"] = cfg->subject.empty() ? "default" : cfg->subject;
    if (auto p = device.protocol_stats(); !p.is_null()) stats["protocol"] = p;
    if (stats["stiffness"].value("setpoints_for_another_actuator", 0) > 0)
      exo::rt::log_error("{}: {} stiffness set points were for another actuator than this {} and were not applied",
                         common.name, stats["stiffness"]["setpoints_for_another_actuator"].get<uint64_t>(),
                         stats["stiffness"]["actuator"].get<std::string>());
    svc.write_stats(stats);
    return stats.contains("error") ? 3 : 0;
  } catch (const std::exception& ex) {
    exo::rt::log_error("{}", ex.what());
    return 1;
  }
}
