// controller: human estimate + joint state -> actuator command, data-driven: it computes when the
// joint state and the estimate of a sensor sample are both there (one pass down the chain per
// cycle). A thin process around the controller the manifest's `mode` selects:
//   off, transparent, admittance   exo::control::Controller (Chen eq. 21 with fixed parameters)
//   rbfaac, fixed-aac              exo::control::assist::Rbfaac (Chen Sec. IV-B; fixed-aac: no adaptation)
//   tele-impedance                 exo::control::assist::TeleImpedance (Karavas eq. 14), its stiffness
//                                  from the planner's mapping (exo/stiffness_setpoint requested_nm_per_rad)
//   voluntary                      exo::control::assist::VoluntaryAssist (Zhu eq. 18-19) on the
//                                  actuator's elastic torque (joint state's spring_torque_nm)
// The other keys go to that controller's configuration. Mode changes (among off, transparent and
// the configured controller) and parameter changes arrive as operator commands and are refused
// with a reason where unsafe (in a controlled stop or e-stop) or out of range. A change is checked
// on the command's thread against the cycle's latest state snapshot and applied by the cycle
// between two steps, through lock-free slots: the cycle takes no lock and allocates nothing.
#include <algorithm>
#include <array>
#include <iostream>
#include <variant>

#include "exo/control/assist.hpp"
#include "exo/control/controller.hpp"
#include "exo/runtime/clock.hpp"
#include "exo/runtime/latest.hpp"
#include "exo/runtime/log.hpp"
#include "exo/runtime/sample_pairing.hpp"
#include "exo/runtime/service.hpp"

namespace {

namespace ctl = exo::control;
namespace assist = exo::control::assist;

// ActuatorCommand::controller_mode values.
enum class ServiceMode : uint8_t { Off = 0, Transparent = 1, Admittance = 2, Rbfaac = 3, FixedAac = 4, TeleImpedance = 5, Voluntary = 6 };
constexpr std::array<std::string_view, 7> kModeNames{"off", "transparent", "admittance", "rbfaac", "fixed-aac", "tele-impedance",
                                                     "voluntary"};
std::optional<ServiceMode> parse_mode(std::string_view s) {
  for (size_t i = 0; i < kModeNames.size(); ++i)
    if (s == kModeNames[i]) return static_cast<ServiceMode>(i);
  return std::nullopt;
}
std::string_view mode_name(ServiceMode m) { return kModeNames[static_cast<size_t>(m) % kModeNames.size()]; }
bool is_assist(ServiceMode m) { return m >= ServiceMode::Rbfaac; }

// The assist controller a run is configured with (none: the base modes only).
struct RbfaacSlot {
  assist::Rbfaac controller;
  assist::RbfaacState state;
};
struct TeleSlot {
  assist::TeleImpedance controller;
  assist::TeleImpedanceState state;
};
struct VoluntarySlot {
  assist::VoluntaryAssist controller;
  assist::VoluntaryState state;
};
using AssistSlot = std::variant<std::monostate, RbfaacSlot, TeleSlot, VoluntarySlot>;
using AssistState = std::variant<std::monostate, assist::RbfaacState, assist::TeleImpedanceState, assist::VoluntaryState>;

struct ParameterChange {
  uint64_t request_id = 0;
  char name[32] = {};
  double value = 0.0;
};

struct Configuration {
  ServiceMode start_mode = ServiceMode::Off;
  ServiceMode assist_mode = ServiceMode::Off;  // the configured assist controller, Off = none
  ctl::ControllerParams base;
  std::optional<assist::RbfaacParams> rbfaac;
  std::optional<assist::TeleImpedanceParams> tele;
  std::optional<assist::VoluntaryParams> voluntary;
};

std::optional<Configuration> configure(const exo::rt::CommonOptions& common) {
  std::vector<std::string> errors;
  auto kv = exo::rt::parse_params(common.params, {}, errors);
  Configuration c;
  const std::string mode = kv.count("mode") ? kv["mode"] : "off";
  const auto m = parse_mode(mode);
  if (!m) {
    std::string list;
    for (auto n : kModeNames) list += (list.empty() ? "" : ", ") + std::string(n);
    errors.push_back("parameter mode='" + mode + "': expected " + list);
  } else {
    c.start_mode = *m;
  }
  auto take = [&](auto parsed) {
    if (parsed)
      for (const auto& e : parsed->validate()) errors.push_back(e);
    return parsed;
  };
  // `assist` configures an assist controller to switch to later (exoctl mode) while `mode` starts
  // off or transparent; without it, an assist `mode` is both.
  std::optional<ServiceMode> assist = m && is_assist(*m) ? m : std::nullopt;
  if (auto it = kv.find("assist"); it != kv.end()) {
    const auto a = parse_mode(it->second);
    if (!a || !is_assist(*a)) {
      errors.push_back("parameter assist='" + it->second + "': expected rbfaac, fixed-aac, tele-impedance or voluntary");
    } else if (m && is_assist(*m) && *m != *a) {
      errors.push_back("parameter assist='" + it->second + "' and mode='" + mode + "': an assist mode must be the configured assist");
    } else if (m && *m == ServiceMode::Admittance) {
      // As at run time: admittance's parameters belong to the base controller, not to an assist.
      errors.push_back("parameter assist='" + it->second + "' and mode='admittance': start off or transparent with an assist");
    } else {
      assist = a;
    }
    kv.erase(it);
  }
  if (assist) {
    const auto am = assist;  // a copy: GCC 12 -O2 reports the optional's own payload as maybe-uninitialized
    c.assist_mode = *am;
    kv.erase("mode");
    if (*am == ServiceMode::Rbfaac || *am == ServiceMode::FixedAac) {
      if (*am == ServiceMode::FixedAac) {
        if (kv.count("adapt")) errors.push_back("parameter adapt: fixed-aac does not adapt (use mode rbfaac)");
        kv["adapt"] = "false";
      }
      c.rbfaac = take(assist::rbfaac_params_from_config(kv, errors));
    } else if (*am == ServiceMode::TeleImpedance) {
      c.tele = take(assist::tele_impedance_params_from_config(kv, errors));
    } else {
      c.voluntary = take(assist::voluntary_params_from_config(kv, errors));
    }
    // off and transparent stay available (exo::control's, default parameters).
    if (auto b = ctl::params_from_config({}, errors)) c.base = *b;
  } else if (m) {
    if (auto b = take(ctl::params_from_config(kv, errors))) c.base = *b;
  }
  if (!errors.empty()) {
    exo::rt::report_config_errors(common.name, errors);
    return std::nullopt;
  }
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  exo::rt::ServiceCommandLine cli("controller: off / transparent / admittance / rbfaac / fixed-aac / tele-impedance / voluntary");
  if (const int code = cli.parse(argc, argv, "controller"); code >= 0) return code;
  const auto& common = cli.common;
  const auto config = configure(common);
  if (!config) return 2;
  if (cli.check_only) return 0;
  try {
    exo::rt::Service::install_signal_handlers();
    exo::rt::Service svc("controller", common);
    const ctl::Controller base(config->base);
    ctl::ControllerState base_state = base.initial_state();
    AssistSlot slot;
    if (config->rbfaac) {
      assist::Rbfaac r(*config->rbfaac);
      auto s = r.initial_state();
      slot.emplace<RbfaacSlot>(RbfaacSlot{std::move(r), s});
    } else if (config->tele) {
      assist::TeleImpedance t(*config->tele);
      auto s = t.initial_state();
      slot.emplace<TeleSlot>(TeleSlot{std::move(t), s});
    } else if (config->voluntary) {
      assist::VoluntaryAssist v(*config->voluntary);
      auto s = v.initial_state();
      slot.emplace<VoluntarySlot>(VoluntarySlot{std::move(v), s});
    }
    std::atomic<uint8_t> mode{static_cast<uint8_t>(config->start_mode)};
    std::atomic<uint8_t> safety_level{exo_kLevelOk};
    ServiceMode applied_mode = ServiceMode::Off;
    // A cycle pairs the joint state and the estimate of the same sensor sample, whichever arrives
    // second (see sample_pairing.hpp); the estimate stream counts as stale 5 samples (5 ms)
    // behind the joint stream.
    exo::rt::SamplePairing<exo_JointState, exo_HumanEstimate> pairing(5);
    exo::rt::Latest<exo_StiffnessSetpoint> stiffness;
    // Lock-step: the planner's set points of the last samples, by sample (see the tele cycle).
    std::array<exo::rt::Latest<exo_StiffnessSetpoint>, 4> recent_stiffness;
    const bool lockstep = svc.options().lockstep;
    // Operator -> cycle: the newest accepted parameter change; cycle -> operator: its state.
    exo::rt::Latest<ParameterChange> pending_change;
    uint64_t applied_change_version = 0;
    exo::rt::Latest<AssistState> state_snapshot;
    std::atomic<uint64_t> changes_refused_at_apply{0};
    // Commands per applied mode and per status flag (so a run shows why torque was off).
    std::array<std::atomic<uint64_t>, kModeNames.size()> commands_by_mode{};
    std::array<std::atomic<uint64_t>, 3> commands_by_flag{};
    std::atomic<uint64_t> tele_without_setpoint{0};

    auto command_writer = svc.writer<exo_ActuatorCommand>(exo::rt::topics::kActuatorCommand);
    auto reply_writer = svc.writer<exo_CommandReply>(exo::rt::topics::kOperatorReply, false);

    // Applies the newest accepted parameter change to the assist state (between two steps).
    auto apply_change = [&] {
      if (pending_change.version() == applied_change_version) return;
      applied_change_version = pending_change.version();
      ParameterChange change;
      if (!pending_change.load(change)) return;
      const bool ok = std::visit(
          [&](auto& s) {
            if constexpr (std::is_same_v<std::decay_t<decltype(s)>, std::monostate>) return false;
            else return !s.controller.set_parameter(change.name, change.value, s.state).has_value();
          },
          slot);
      // Refused only if the state moved between the check and now (e.g. adapted M_d, K_d).
      if (!ok) changes_refused_at_apply.fetch_add(1, std::memory_order_relaxed);
    };

    // One control cycle answering `joint`; `e` is null when the estimate stream is stale. Runs
    // under the pairing's lock, once per sensor sample.
    auto cycle = [&](const exo_JointState& joint, const exo_HumanEstimate* e, int64_t t0) {
      apply_change();
      // At controlled stop or e-stop the controller holds no torque: the supervisor decides.
      const uint8_t level = safety_level.load(std::memory_order_relaxed);
      const ServiceMode m = level >= exo_kLevelControlledStop ? ServiceMode::Off : static_cast<ServiceMode>(mode.load());
      const bool estimate_valid = e != nullptr && (e->validity & 0xffu) == 0;
      const double tau_h = e ? e->torque_nm : 0.0;
      exo_ActuatorCommand c{};
      c.source_seq = joint.source_seq;
      c.source_stamp_ns = joint.source_stamp_ns;
      if (is_assist(m) && m != applied_mode) {
        // Re-entering an assist controller: a fresh start (its own re-entry logic), tunables kept.
        std::visit(
            [](auto& s) {
              if constexpr (!std::is_same_v<std::decay_t<decltype(s)>, std::monostate>) {
                auto tunables = s.state.tunables;
                s.state = s.controller.initial_state();
                s.state.tunables = tunables;
              }
            },
            slot);
      }
      applied_mode = m;
      if (auto* r = std::get_if<RbfaacSlot>(&slot); r && is_assist(m)) {
        const auto o = r->controller.step({tau_h, estimate_valid, joint.knee_angle_rad, joint.knee_velocity_rad_s}, r->state);
        c.motor_mode = o.motor_on ? exo_kMotorTorque : exo_kMotorOff;
        c.torque_ref_nm = o.torque_ref_nm;
        c.reference_angle_rad = o.reference_angle_rad;
        c.reference_velocity_rad_s = o.reference_velocity_rad_s;
        c.status = o.flags;
        c.internals[0] = o.mass, c.internals[1] = o.damping, c.internals[2] = o.stiffness;
        state_snapshot.store(AssistState{r->state});
      } else if (auto* t = std::get_if<TeleSlot>(&slot); t && is_assist(m)) {
        // Real time: the newest set point, if at most 50 samples old. Lock-step: the planner's set
        // point of sample k - 2, which is always here by joint state k, so the run does not
        // depend on timing: the device waited for the planner's k - 1 before making k, and the
        // planner wrote k - 1 after k - 2 had gone to every reader (one socket brings a Cyclone
        // participant its samples in order).
        exo_StiffnessSetpoint sp{};
        const bool have =
            lockstep ? joint.source_seq > 2 && recent_stiffness[(joint.source_seq - 2) % 4].load(sp) &&
                           sp.source_seq == joint.source_seq - 2
                     : stiffness.load(sp) && joint.source_seq - std::min(joint.source_seq, sp.source_seq) <= 50;
        if (!have) tele_without_setpoint.fetch_add(1, std::memory_order_relaxed);
        // Without a recent set point (planner gone) the impedance has no stiffness: damping only.
        const auto o = t->controller.step(
            {tau_h, estimate_valid, have ? sp.requested_nm_per_rad : 0.0, joint.knee_angle_rad, joint.knee_velocity_rad_s},
            t->state);
        c.motor_mode = o.motor_on ? exo_kMotorTorque : exo_kMotorOff;
        c.torque_ref_nm = o.torque_ref_nm;
        c.reference_angle_rad = o.equilibrium_rad;
        c.reference_velocity_rad_s = o.equilibrium_rate_rad_s;
        c.status = o.flags;
        c.internals[0] = o.equilibrium_rad, c.internals[1] = o.stiffness_nm_per_rad;
        state_snapshot.store(AssistState{t->state});
      } else if (auto* v = std::get_if<VoluntarySlot>(&slot); v && is_assist(m)) {
        const auto o = v->controller.step({tau_h, estimate_valid, joint.spring_torque_nm}, v->state);
        c.motor_mode = o.motor_on ? exo_kMotorTorque : exo_kMotorOff;
        c.torque_ref_nm = o.torque_ref_nm;
        c.reference_angle_rad = joint.knee_angle_rad;  // no trajectory: assistance follows the user
        c.reference_velocity_rad_s = joint.knee_velocity_rad_s;
        c.status = o.flags;
        c.internals[0] = o.assist_torque_nm, c.internals[1] = o.torque_error_nm, c.internals[2] = o.pid_output;
        state_snapshot.store(AssistState{v->state});
      } else {
        ctl::ControllerInput in;
        in.mode = m == ServiceMode::Transparent ? ctl::Mode::Transparent
                  : m == ServiceMode::Admittance ? ctl::Mode::Admittance
                                                 : ctl::Mode::Off;
        in.human_torque_nm = tau_h;
        in.estimate_valid = estimate_valid;
        in.knee_angle_rad = joint.knee_angle_rad;
        in.knee_velocity_rad_s = joint.knee_velocity_rad_s;
        const ctl::ControllerOutput o = base.step(in, base_state);
        c.motor_mode = o.motor_on ? exo_kMotorTorque : exo_kMotorOff;
        c.torque_ref_nm = o.torque_ref_nm;
        c.reference_angle_rad = o.reference_angle_rad;
        c.reference_velocity_rad_s = o.reference_velocity_rad_s;
        c.status = o.flags;
        applied_mode = static_cast<ServiceMode>(o.mode);  // Off after invalid input
      }
      c.controller_mode = static_cast<uint8_t>(applied_mode);
      command_writer.write(c);
      commands_by_mode[static_cast<size_t>(applied_mode) % kModeNames.size()].fetch_add(1, std::memory_order_relaxed);
      for (size_t b = 0; b < 3; ++b)
        if (c.status & (1u << b)) commands_by_flag[b].fetch_add(1, std::memory_order_relaxed);
      svc.stats().compute.record_ns(exo::rt::mono_ns() - t0);
      svc.stats().cycles.fetch_add(1, std::memory_order_relaxed);
    };

    auto joint_reader = svc.reader<exo_JointState>(
        exo::rt::topics::kJointState, [&](const exo_JointState& j, const exo::rt::SampleMeta& m) {
          pairing.on_primary(j, [&](const exo_JointState& jj, const exo_HumanEstimate* e) { cycle(jj, e, m.received_mono_ns); });
        });
    auto estimate_reader = svc.reader<exo_HumanEstimate>(
        exo::rt::topics::kHumanEstimate, [&](const exo_HumanEstimate& e, const exo::rt::SampleMeta& m) {
          pairing.on_secondary(e, [&](const exo_JointState& j, const exo_HumanEstimate* est) { cycle(j, est, m.received_mono_ns); });
        });
    auto safety_reader = svc.reader<exo_SafetyState>(
        exo::rt::topics::kSafetyState,
        [&](const exo_SafetyState& s, const exo::rt::SampleMeta&) { safety_level.store(s.level); });
    // Only tele-impedance reads the planner; the reader is optional (it does not hold start-up).
    std::optional<decltype(svc.reader<exo_StiffnessSetpoint>(exo::rt::topics::kStiffnessSetpoint,
                                                               [](const exo_StiffnessSetpoint&, const exo::rt::SampleMeta&) {},
                                                               {}, false))>
        stiffness_reader;
    if (config->tele)
      stiffness_reader.emplace(svc.reader<exo_StiffnessSetpoint>(
          exo::rt::topics::kStiffnessSetpoint,
          [&](const exo_StiffnessSetpoint& s, const exo::rt::SampleMeta&) {
            stiffness.store(s);
            recent_stiffness[s.source_seq % 4].store(s);
          },
          {}, false));

    auto answer = [&](const exo_OperatorCommand& cmd, bool accepted, const std::string& reason) {
      exo_CommandReply r{};
      r.request_id = cmd.request_id;
      exo::rt::set_string(r.responder, svc.name());
      r.accepted = accepted;
      exo::rt::set_string(r.reason, reason);
      reply_writer.write(r);
      exo::rt::log_info("{}: {} '{}' by {}: {}", svc.name(), cmd.kind == exo_kCommandSetMode ? "mode change to" : "parameter",
                        cmd.name, cmd.operator_name, reason);
    };
    const ServiceMode assist_mode = config->assist_mode;
    auto operator_reader = svc.reader<exo_OperatorCommand>(
        exo::rt::topics::kOperatorCommand,
        [&](const exo_OperatorCommand& cmd, const exo::rt::SampleMeta&) {
          if (svc.name() != cmd.target) return;
          const bool stopped = safety_level.load() >= exo_kLevelControlledStop;
          if (cmd.kind == exo_kCommandSetMode) {
            const auto m = parse_mode(cmd.name);
            std::string available = "off, transparent, " +
                                    std::string(assist_mode == ServiceMode::Off ? "admittance" : mode_name(assist_mode));
            if (!m)
              answer(cmd, false, std::string("unknown mode '") + cmd.name + "' (" + available + ")");
            else if (is_assist(*m) ? *m != assist_mode : (*m == ServiceMode::Admittance && assist_mode != ServiceMode::Off))
              answer(cmd, false, std::string("mode ") + cmd.name + " is not configured in this run (" + available + ")");
            else if (*m != ServiceMode::Off && stopped)
              answer(cmd, false, "refused: the supervisor is in controlled stop or e-stop; reset first");
            else {
              mode.store(static_cast<uint8_t>(*m));
              answer(cmd, true, std::string("mode ") + cmd.name);
            }
            return;
          }
          if (cmd.kind != exo_kCommandSetParameter) return;
          if (stopped) return answer(cmd, false, "refused: the supervisor is in controlled stop or e-stop; reset first");
          if (std::holds_alternative<std::monostate>(slot))
            return answer(cmd, false, "no run-time parameters in mode " + std::string(mode_name(static_cast<ServiceMode>(mode.load()))));
          AssistState snapshot;
          const bool have_snapshot = state_snapshot.load(snapshot);
          const std::optional<std::string> why = std::visit(
              [&](auto& s) -> std::optional<std::string> {
                if constexpr (std::is_same_v<std::decay_t<decltype(s)>, std::monostate>) {
                  return "no controller";
                } else {
                  using State = std::decay_t<decltype(s.state)>;
                  const State* st = have_snapshot ? std::get_if<State>(&snapshot) : nullptr;
                  return s.controller.validate_change(cmd.name, cmd.value, st ? *st : s.controller.initial_state());
                }
              },
              slot);
          if (why) return answer(cmd, false, *why);
          ParameterChange change;
          change.request_id = cmd.request_id;
          exo::rt::set_string(change.name, cmd.name);
          change.value = cmd.value;
          pending_change.store(change);
          answer(cmd, true, std::string(cmd.name) + " = " + std::to_string(cmd.value) + " from the next cycle");
        },
        {}, false);
    if (!svc.wait_until_ready()) return 3;
    exo::rt::log_info("{}: active, mode {}", svc.name(), mode_name(static_cast<ServiceMode>(mode.load())));
    while (!exo::rt::Service::stop_requested()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    nlohmann::json by_mode = nlohmann::json::object();
    for (size_t i = 0; i < kModeNames.size(); ++i)
      if (commands_by_mode[i].load() || i < 3) by_mode[std::string(kModeNames[i])] = commands_by_mode[i].load();
    nlohmann::json stats = {
        {"mode", mode_name(static_cast<ServiceMode>(mode.load()))},
        {"commands_by_mode", by_mode},
        {"commands_flagged", {{"reference_clamped", commands_by_flag[0].load()},
                              {"torque_saturated", commands_by_flag[1].load()},
                              {"input_invalid", commands_by_flag[2].load()}}},
        {"commands_without_estimate", pairing.without_secondary()},
        {"commands_with_older_estimate", pairing.with_older_secondary()},
        {"parameter_changes_refused_at_apply", changes_refused_at_apply.load()}};
    if (config->tele) stats["commands_without_stiffness_setpoint"] = tele_without_setpoint.load();
    if (auto* r = std::get_if<RbfaacSlot>(&slot))
      stats["adapted"] = {{"mass", r->state.tunables.mass}, {"damping", r->state.tunables.damping},
                          {"stiffness", r->state.tunables.stiffness}};
    svc.write_stats(stats);
    return 0;
  } catch (const std::exception& ex) {
    exo::rt::log_error("{}", ex.what());
    return 1;
  }
}
