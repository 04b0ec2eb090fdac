// safety-supervisor: watches every stream, heartbeat and sample; owns safety/state (latched
// e-stop) and safety/events. A thin process around exo::safety::Supervisor.
//
// Threads: middleware callbacks only record (atomics and latest-value slots); one 1 kHz tick
// thread feeds the library, publishes the state and drains the events. The library object is
// touched by the tick and, for operator commands, under a mutex held for microseconds.
#include <algorithm>
#include <array>
#include <cmath>
#include <iostream>
#include <mutex>

#include "exo/runtime/clock.hpp"
#include "exo/runtime/latest.hpp"
#include "exo/runtime/log.hpp"
#include "exo/common/parse_number.hpp"
#include "exo/runtime/service.hpp"
#include "exo/safety/supervisor.hpp"

namespace {

using exo::rt::Latest;

// Lock-step: the silence thresholds stretched this much, so that a host stall of 20 ms (seen in
// CI) is not taken for a silent stream (the policy's controlled stop: 20 ms of silence).
constexpr double kLockstepSilenceScale = 10.0;

struct StreamWatch {
  int index = -1;
  std::atomic<uint64_t> samples{0};
  std::atomic<int64_t> last_arrival_ns{0};
  std::atomic<uint64_t> last_seq{0};
  std::atomic<uint64_t> deadline_misses{0};
  std::atomic<int32_t> alive{-1};
  uint64_t seen_samples = 0, seen_misses = 0;
  int32_t seen_alive = -1;
};

struct ServiceWatch {
  std::atomic<int64_t> last_ns{0};
  std::atomic<uint8_t> lifecycle{0};
  std::atomic<uint64_t> beats{0};
  uint64_t seen = 0;
};

// A sample the tick must see even if a newer one replaces it before the tick runs: anything
// non-finite or beyond a warning limit of the policy.
bool suspicious(const exo_JointState& j, const exo::safety::JointStateChecks& c) {
  const double deg = j.knee_angle_rad * 180.0 / exo::safety::kPi;
  return !std::isfinite(j.knee_angle_rad) || !std::isfinite(j.knee_velocity_rad_s) ||
         !std::isfinite(j.spring_torque_nm) || !(deg >= c.knee_soft_min_deg && deg <= c.knee_soft_max_deg) ||
         !(std::fabs(j.knee_velocity_rad_s) <= c.knee_velocity_warning_rad_s) ||
         !(std::fabs(j.spring_torque_nm) <= c.spring_torque_warning_nm);
}

}  // namespace

int main(int argc, char** argv) {
  exo::rt::ServiceCommandLine cli("safety-supervisor: deadlines, liveliness, limits; latched e-stop");
  auto& app = cli.app;
  double state_hz = 50.0;
  app.add_option("--state-hz", state_hz, "safety/state publication rate")->check(CLI::Range(1.0, 1000.0));
  // 500 Hz: every escalation threshold of the policy is 20 ms or more, and a single corrupt
  // sample is kept for the tick by the readers, so a 2 ms tick loses nothing and halves wake-ups.
  double tick_hz = 500.0;
  app.add_option("--tick-hz", tick_hz, "rate of the supervision tick")->check(CLI::Range(100.0, 1000.0));
  if (const int code = cli.parse(argc, argv, "safety-supervisor"); code >= 0) return code;
  const auto& common = cli.common;

  std::vector<std::string> errors;
  auto kv = exo::rt::parse_params(common.params, {"policy", "device", "planner", "lockstep_silence_scale"}, errors);
  std::string policy_path = kv.count("policy") ? kv["policy"] : exo::rt::find_deploy_file("safety-policy.yaml");
  if (policy_path.empty()) errors.push_back("no safety policy: pass -p policy=deploy/safety-policy.yaml");
  std::optional<exo::safety::Policy> policy;
  if (errors.empty()) policy = exo::safety::Policy::load_yaml(policy_path, errors);
  // The policy is written for exo-sim as the device; another device service takes its place.
  if (policy && kv.count("device") && policy->rename_service("exo-sim", kv["device"]) == 0)
    errors.push_back("parameter device=" + kv["device"] + ": " + policy_path +
                     " names no service exo-sim (the device it is written for) to replace");
  // A manifest with a stiffness planner names it: its set points are watched too.
  if (policy && kv.count("planner")) {
    if (std::any_of(policy->streams.begin(), policy->streams.end(),
                    [](const auto& s) { return s.topic == exo::rt::topics::kStiffnessSetpoint; }))
      errors.push_back("parameter planner=" + kv["planner"] + ": " + policy_path + " watches " +
                       exo::rt::topics::kStiffnessSetpoint + " already");
    else
      policy->add_stream(exo::rt::topics::kStiffnessSetpoint, kv["planner"]);
  }
  // A lock-step run has no wall clock of its own: the plant waits for every process, so a host
  // stall pauses it too and a silent stream is no danger to anyone. Its silence thresholds are
  // stretched, tenfold unless lockstep_silence_scale says otherwise (a real device's run keeps the
  // policy's).
  double silence_scale = common.lockstep ? kLockstepSilenceScale : 1.0;
  const bool scale_given = exo::number_param(kv, "lockstep_silence_scale", 1.0, 1000.0, silence_scale, errors);
  if ((scale_given || common.lockstep) && policy)
    for (auto& s : policy->streams) {
      s.silence_controlled_stop_ns = static_cast<int64_t>(static_cast<double>(s.silence_controlled_stop_ns) * silence_scale);
      s.silence_estop_ns = static_cast<int64_t>(static_cast<double>(s.silence_estop_ns) * silence_scale);
    }
  if (!errors.empty() || !policy) return exo::rt::report_config_errors(common.name, errors);
  if (cli.check_only) return 0;
  try {
    exo::rt::Service::install_signal_handlers();
    exo::rt::Service svc("safety-supervisor", common);
    exo::safety::Supervisor sup(*policy);
    std::mutex sup_mu;  // tick thread and operator commands only

    std::vector<std::unique_ptr<StreamWatch>> watches;
    auto watch_for = [&](const std::string& topic) -> StreamWatch* {
      const int idx = sup.stream_index(topic);
      if (idx < 0) return nullptr;
      watches.push_back(std::make_unique<StreamWatch>());
      watches.back()->index = idx;
      return watches.back().get();
    };
    auto events_for = [&](StreamWatch* w) {
      exo::rt::ReaderCallbacks cb;
      cb.on_deadline_missed = [w](uint64_t total) { w->deadline_misses.store(total); };
      cb.on_liveliness_changed = [w](int32_t alive, int32_t) { w->alive.store(alive); };
      return cb;
    };
    auto record = [](StreamWatch* w, uint64_t seq, const exo::rt::SampleMeta& m) {
      w->last_seq.store(seq, std::memory_order_relaxed);
      w->last_arrival_ns.store(m.received_mono_ns, std::memory_order_relaxed);
      w->samples.fetch_add(1, std::memory_order_release);
    };

    // The last sample, and the last bad one (so a single corrupt sample is never overwritten
    // before the tick sees it).
    Latest<exo_JointState> joint_latest, joint_bad;
    Latest<exo_HumanEstimate> estimate_latest;
    Latest<exo_ActuatorCommand> command_latest, command_bad;
    Latest<exo_StiffnessSetpoint> setpoint_latest, setpoint_bad;

    std::vector<exo::rt::Reader<exo_JointState>> joint_readers;
    std::vector<exo::rt::Reader<exo_EmgFrame>> emg_readers;
    std::vector<exo::rt::Reader<exo_HumanEstimate>> estimate_readers;
    std::vector<exo::rt::Reader<exo_ActuatorCommand>> command_readers;
    std::vector<exo::rt::Reader<exo_StiffnessSetpoint>> setpoint_readers;
    for (const auto& s : policy->streams) {
      StreamWatch* w = watch_for(s.topic);
      const char* t = s.topic.c_str();
      if (s.topic == exo::rt::topics::kJointState) {
        joint_readers.push_back(svc.reader<exo_JointState>(t, [&, w](const exo_JointState& j, const exo::rt::SampleMeta& m) {
          joint_latest.store(j);
          if (suspicious(j, policy->joint_state)) joint_bad.store(j);
          record(w, j.source_seq, m);
        }, events_for(w)));
      } else if (s.topic == exo::rt::topics::kEmgRaw) {
        emg_readers.push_back(svc.reader<exo_EmgFrame>(t, [&, w](const exo_EmgFrame& f, const exo::rt::SampleMeta& m) {
          record(w, f.source_seq, m);
        }, events_for(w)));
      } else if (s.topic == exo::rt::topics::kHumanEstimate) {
        estimate_readers.push_back(svc.reader<exo_HumanEstimate>(t, [&, w](const exo_HumanEstimate& e, const exo::rt::SampleMeta& m) {
          estimate_latest.store(e);
          record(w, e.source_seq, m);
        }, events_for(w)));
      } else if (s.topic == exo::rt::topics::kActuatorCommand) {
        command_readers.push_back(svc.reader<exo_ActuatorCommand>(t, [&, w](const exo_ActuatorCommand& c, const exo::rt::SampleMeta& m) {
          command_latest.store(c);
          if (!(std::fabs(c.torque_ref_nm) <= policy->command.torque_ref_limit_nm)) command_bad.store(c);
          record(w, c.source_seq, m);
        }, events_for(w)));
      } else if (s.topic == exo::rt::topics::kStiffnessSetpoint) {
        setpoint_readers.push_back(svc.reader<exo_StiffnessSetpoint>(t, [&, w](const exo_StiffnessSetpoint& p, const exo::rt::SampleMeta& m) {
          setpoint_latest.store(p);
          if (p.flags != 0 || !std::isfinite(p.stiffness_ref_nm_per_rad)) setpoint_bad.store(p);
          record(w, p.source_seq, m);
        }, events_for(w)));
      } else {
        throw std::runtime_error(policy_path + ": stream '" + s.topic + "' is not a 1 kHz topic the supervisor knows");
      }
    }

    std::vector<std::unique_ptr<ServiceWatch>> services;
    for (int i = 0; i < sup.service_count(); ++i) services.push_back(std::make_unique<ServiceWatch>());
    auto status_reader = svc.reader<exo_ServiceStatus>(
        exo::rt::topics::kServiceStatus,
        [&](const exo_ServiceStatus& s, const exo::rt::SampleMeta& m) {
          const int i = sup.service_index(s.name);
          if (i < 0) return;
          ServiceWatch& w = *services[static_cast<size_t>(i)];
          w.lifecycle.store(s.lifecycle);
          w.last_ns.store(m.received_mono_ns);
          w.beats.fetch_add(1, std::memory_order_release);
        },
        {}, false);

    auto state_writer = svc.writer<exo_SafetyState>(exo::rt::topics::kSafetyState);
    auto event_writer = svc.writer<exo_SafetyEvent>(exo::rt::topics::kSafetyEvents, false);
    auto reply_writer = svc.writer<exo_CommandReply>(exo::rt::topics::kOperatorReply, false);
    std::atomic<uint64_t> event_seq{0};
    auto publish_event = [&](const exo::safety::Event& e, uint64_t request_id) {
      exo_SafetyEvent ev{};
      exo::rt::set_string(ev.device, svc.options().device);
      ev.seq = event_seq.fetch_add(1) + 1;
      ev.stamp_ns = exo::rt::realtime_ns();
      ev.from_level = static_cast<uint8_t>(e.from);
      ev.to_level = static_cast<uint8_t>(e.to);
      exo::rt::set_string(ev.cause, e.cause);
      exo::rt::set_string(ev.source, e.source);
      exo::rt::set_string(ev.detail, e.detail);
      ev.request_id = request_id;
      event_writer.write(ev);
    };
    auto drain_events = [&](uint64_t request_id) {
      exo::safety::Event e;
      while (sup.pop_event(e)) publish_event(e, request_id);
    };

    auto operator_reader = svc.reader<exo_OperatorCommand>(
        exo::rt::topics::kOperatorCommand,
        [&](const exo_OperatorCommand& cmd, const exo::rt::SampleMeta&) {
          if (cmd.kind != exo_kCommandEStop && cmd.kind != exo_kCommandReset) return;
          exo_CommandReply r{};
          r.request_id = cmd.request_id;
          exo::rt::set_string(r.responder, svc.name());
          {
            std::lock_guard lk(sup_mu);
            const int64_t now = exo::rt::mono_ns();
            if (cmd.kind == exo_kCommandEStop) {
              const std::string source = cmd.operator_name[0] ? cmd.operator_name : "operator";
              sup.request_estop(source, cmd.reason[0] ? cmd.reason : "operator e-stop", now);
              r.accepted = true;
              exo::rt::set_string(r.reason, "e-stop latched");
            } else {
              const exo::safety::ResetResult res = sup.request_reset(cmd.operator_name, cmd.reason, now);
              r.accepted = res.accepted;
              exo::rt::set_string(r.reason, res.reason);
            }
            drain_events(cmd.request_id);
          }
          reply_writer.write(r);
          exo::rt::log_info("{} by '{}' ({}): {} - {}", cmd.kind == exo_kCommandEStop ? "e-stop" : "reset",
                            cmd.operator_name, cmd.reason, r.accepted ? "accepted" : "refused", r.reason);
        },
        {}, false);

    if (!svc.wait_until_ready()) return 3;
    exo::rt::log_info("{}: active, policy {}, {} streams, {} services{}", svc.name(), policy_path,
                      sup.stream_count(), sup.service_count(),
                      silence_scale != 1.0 ? fmt::format(", silence thresholds x{:g}", silence_scale) : std::string());

    const auto period = static_cast<int64_t>(1e9 / tick_hz);
    const auto state_every = static_cast<uint64_t>(std::max(1.0, tick_hz / state_hz));
    exo_SafetyState st{};
    exo::rt::set_string(st.device, svc.options().device);
    uint64_t state_seq = 0;
    uint8_t last_published_level = 255;
    uint64_t seen_bad_joint = 0, seen_bad_command = 0, seen_bad_setpoint = 0;
    { std::lock_guard lk(sup_mu); sup.start(exo::rt::mono_ns()); }
    int64_t next = exo::rt::mono_ns();
    for (uint64_t tick = 0; !exo::rt::Service::stop_requested(); ++tick) {
      next += period;
      exo::rt::sleep_until_mono(next);
      const int64_t now = exo::rt::mono_ns();
      svc.stats().lateness.record_ns(now - next);
      if (now - next > 50 * period) next = now;
      std::lock_guard lk(sup_mu);
      for (auto& wp : watches) {
        StreamWatch& w = *wp;
        const uint64_t n = w.samples.load(std::memory_order_acquire);
        if (n != w.seen_samples) {
          sup.on_sample(w.index, w.last_arrival_ns.load(), w.last_seq.load());
          w.seen_samples = n;
        }
        const uint64_t misses = w.deadline_misses.load();
        for (; w.seen_misses < misses; ++w.seen_misses) sup.on_deadline_missed(w.index, now);
        const int32_t alive = w.alive.load();
        if (alive != w.seen_alive) {
          if (w.seen_alive >= 0 || alive == 0) sup.on_liveliness(w.index, alive > 0, now);
          w.seen_alive = alive;
        }
      }
      for (size_t i = 0; i < services.size(); ++i) {
        ServiceWatch& w = *services[i];
        const uint64_t b = w.beats.load(std::memory_order_acquire);
        if (b != w.seen) {
          sup.on_heartbeat(static_cast<int>(i), w.last_ns.load(), w.lifecycle.load());
          w.seen = b;
        }
      }
      exo_JointState j{};
      if (joint_bad.version() != seen_bad_joint && joint_bad.load(j)) {
        seen_bad_joint = joint_bad.version();
        sup.check_joint_state({j.knee_angle_rad, j.knee_velocity_rad_s, j.spring_torque_nm}, now);
      }
      if (joint_latest.load(j)) sup.check_joint_state({j.knee_angle_rad, j.knee_velocity_rad_s, j.spring_torque_nm}, now);
      exo_HumanEstimate e{};
      if (estimate_latest.load(e)) sup.check_estimate(e.validity, now);
      exo_ActuatorCommand c{};
      if (command_bad.version() != seen_bad_command && command_bad.load(c)) {
        seen_bad_command = command_bad.version();
        sup.check_command(c.torque_ref_nm, c.motor_mode == exo_kMotorTorque, now);
      }
      if (command_latest.load(c)) sup.check_command(c.torque_ref_nm, c.motor_mode == exo_kMotorTorque, now);
      exo_StiffnessSetpoint sp{};
      if (setpoint_bad.version() != seen_bad_setpoint && setpoint_bad.load(sp)) {
        seen_bad_setpoint = setpoint_bad.version();
        sup.check_stiffness_setpoint(sp.stiffness_ref_nm_per_rad, sp.flags, now);
      }
      if (setpoint_latest.load(sp)) sup.check_stiffness_setpoint(sp.stiffness_ref_nm_per_rad, sp.flags, now);
      sup.tick(now);
      drain_events(0);
      const auto level = static_cast<uint8_t>(sup.level());
      if (level != last_published_level || tick % state_every == 0) {
        st.seq = ++state_seq;
        st.stamp_ns = exo::rt::realtime_ns();
        st.level = level;
        st.latched = sup.latched();
        exo::rt::set_string(st.cause, sup.cause());
        exo::rt::set_string(st.source, sup.cause_source());
        state_writer.write(st);
        last_published_level = level;
      }
      svc.stats().compute.record_ns(exo::rt::mono_ns() - now);
      svc.stats().cycles.fetch_add(1, std::memory_order_relaxed);
    }
    // Arrivals are counted by the readers' cycle monitors (every sample); the tick sees only the
    // newest sample of each 2 ms, so the library's own counts are of what it was fed.
    const nlohmann::json readers = svc.reader_stats();
    nlohmann::json streams = nlohmann::json::object();
    for (const auto& s : policy->streams) {
      const auto ss = sup.stream_stats(sup.stream_index(s.topic));
      nlohmann::json j = readers.contains(s.topic) ? readers[s.topic] : nlohmann::json::object();
      j["producer"] = s.producer;
      j["deadline_misses"] = ss.deadline_misses;
      j["samples_seen_by_tick"] = ss.samples;
      streams[s.topic] = j;
    }
    svc.write_stats({{"supervised_streams", streams},
                     {"final_level", exo::safety::to_string(sup.level())},
                     {"events_dropped", sup.events_dropped()}});
    return 0;
  } catch (const std::exception& ex) {
    exo::rt::log_error("{}", ex.what());
    return 1;
  }
}
