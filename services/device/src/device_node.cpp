#include "exo/device/device_node.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <functional>
#include <mutex>

#include "exo/common/parse_number.hpp"
#include "exo/runtime/clock.hpp"
#include "exo/runtime/latest.hpp"
#include "exo/runtime/log.hpp"

namespace exo::device {
namespace {

struct TimedCommand {
  exo_ActuatorCommand command;
  int64_t arrival_ns;
};
struct TimedSetpoint {
  exo_StiffnessSetpoint setpoint;
  int64_t arrival_ns;
};
struct TimedSafety {
  uint8_t level;
  int64_t arrival_ns;
};

// Watchdog trips recorded in the loop without allocating; turned into JSON at the end.
struct TripLog {
  struct Entry {
    double time_s;
    uint32_t trips;
    double ms_since_last_command;
    uint64_t cycle;
  };
  std::array<Entry, 256> entries{};
  size_t count = 0;
  uint64_t dropped = 0;
  void add(const Entry& e) noexcept {
    if (count < entries.size()) entries[count++] = e;
    else ++dropped;
  }
};

}  // namespace

std::vector<std::string> node_param_names(bool lockstep_capable) {
  std::vector<std::string> names = {"command_timeout_ms", "supervisor_timeout_ms", "require_supervisor", "duration_s"};
  if (lockstep_capable) names.insert(names.end(), {"mode", "lockstep_timeout_ms"});
  return names;
}

void node_options_from_params(const std::map<std::string, std::string>& kv, bool lockstep_capable,
                              DeviceNodeOptions& o, std::vector<std::string>& errors) {
  double v = 0;
  if (lockstep_capable) {
    if (auto it = kv.find("mode"); it != kv.end()) {
      if (it->second == "lockstep") o.lockstep = true;
      else if (it->second == "realtime") o.lockstep = false;
      else errors.push_back("parameter mode='" + it->second + "': expected realtime or lockstep");
    }
    if (number_param(kv, "lockstep_timeout_ms", 1, 10000, v, errors)) o.lockstep_timeout_ns = static_cast<int64_t>(v * 1e6);
  }
  if (number_param(kv, "command_timeout_ms", 1, 1000, v, errors))
    o.watchdog.command_timeout_ns = static_cast<int64_t>(v * 1e6);
  if (number_param(kv, "supervisor_timeout_ms", 10, 10000, v, errors))
    o.watchdog.supervisor_timeout_ns = static_cast<int64_t>(v * 1e6);
  if (auto it = kv.find("require_supervisor"); it != kv.end()) {
    if (it->second == "true") o.watchdog.require_supervisor = true;
    else if (it->second == "false") o.watchdog.require_supervisor = false;
    else errors.push_back("parameter require_supervisor='" + it->second + "': expected true or false");
  }
  if (number_param(kv, "duration_s", 0, 1e6, v, errors)) o.duration_s = v;
}

nlohmann::json run_device_node(rt::Service& svc, Device& device, const DeviceNodeOptions& opt) {
  rt::Latest<TimedCommand> latest_command;
  rt::Latest<TimedSafety> latest_safety;
  rt::LatencyHistogram e2e;  // sensor sample -> command arrival at the device
  std::atomic<uint64_t> published_seq{0};
  std::atomic<uint64_t> commands_received{0}, commands_early{0};
  // Lock-step: the command listener and the node's thread take turns running cycles (see the
  // loop below); this state is theirs alone, under step_mu.
  std::mutex step_mu;
  std::condition_variable step_cv;  // the loop is over
  bool lockstep_running = false;
  uint64_t lockstep_next = 1;       // the cycle to run next
  int64_t lockstep_last_ns = 0;     // when the last cycle ran
  uint64_t lockstep_command_seq = 0, lockstep_setpoint_seq = 0;  // the newest that arrived
  bool lockstep_awaits_setpoints = false;
  uint64_t lockstep_setpoints_awaited_from = 0;  // the first cycle that waited for a set point
  std::function<void()> lockstep_step;
  // Cycle k runs once the command answering k - 1 is here and, in a run with a stiffness planner,
  // its set point of k - 1 too: every cycle then uses the same inputs whatever the timing.
  auto lockstep_ready = [&] {
    return lockstep_running && lockstep_command_seq + 1 >= lockstep_next &&
           (!lockstep_awaits_setpoints || lockstep_setpoint_seq + 1 >= lockstep_next);
  };

  auto joint_writer = svc.writer<exo_JointState>(rt::topics::kJointState);
  auto emg_writer = svc.writer<exo_EmgFrame>(rt::topics::kEmgRaw);
  auto command_reader = svc.reader<exo_ActuatorCommand>(
      rt::topics::kActuatorCommand, [&](const exo_ActuatorCommand& c, const rt::SampleMeta& m) {
        latest_command.store({c, m.received_mono_ns});
        commands_received.fetch_add(1, std::memory_order_relaxed);
        // In time = it answers the newest sample, i.e. arrived before the next one was made.
        if (c.source_seq == published_seq.load(std::memory_order_acquire)) {
          e2e.record_ns(m.received_mono_ns - c.source_stamp_ns);
          commands_early.fetch_add(1, std::memory_order_relaxed);
        }
        if (opt.lockstep) {
          std::lock_guard lk(step_mu);
          lockstep_command_seq = std::max(lockstep_command_seq, c.source_seq);
          if (lockstep_ready()) lockstep_step();  // here and now
        }
      });
  rt::Latest<TimedSetpoint> latest_setpoint;
  std::atomic<uint64_t> setpoints_received{0};
  // Not required: a fixed-stiffness actuator runs without a planner.
  auto setpoint_reader = svc.reader<exo_StiffnessSetpoint>(
      rt::topics::kStiffnessSetpoint,
      [&](const exo_StiffnessSetpoint& s, const rt::SampleMeta& m) {
        latest_setpoint.store({s, m.received_mono_ns});
        setpoints_received.fetch_add(1, std::memory_order_relaxed);
        if (opt.lockstep) {
          std::lock_guard lk(step_mu);
          lockstep_setpoint_seq = std::max(lockstep_setpoint_seq, s.source_seq);
          // A planner not yet matched at the loop's start is awaited from its first set point on.
          if (lockstep_running && !lockstep_awaits_setpoints) {
            lockstep_awaits_setpoints = true;
            lockstep_setpoints_awaited_from = lockstep_next;
          }
          if (lockstep_ready()) lockstep_step();
        }
      },
      {}, false);
  auto safety_reader = svc.reader<exo_SafetyState>(
      rt::topics::kSafetyState, [&](const exo_SafetyState& s, const rt::SampleMeta& m) {
        latest_safety.store({s.level, m.received_mono_ns});
      });

  if (!svc.wait_until_ready()) return {{"error", "start-up failed"}};
  rt::log_info("{}: loop starts ({}), {}", svc.name(), opt.lockstep ? "lock-step" : (device.paced() ? "paced by the device" : "real time"),
               svc.apply_realtime());

  TripLog trip_log;
  exo_JointState joint{};
  exo_EmgFrame emg{}, next_emg{};
  uint64_t emg_sent_ahead = 0;  // the cycle whose EMG next_emg() gave and the node sent
  uint64_t commands_applied = 0;
  double tracking_sq_sum = 0.0;
  uint64_t tracking_n = 0;
  uint32_t last_trips = ~0u;
  int64_t last_valid_command_ns = 0;
  uint64_t lockstep_timeouts = 0;
  bool device_stopped = false;  // a paced device ended the loop (closed, failed, timed out)
  int64_t last_wake = 0;

  const int64_t start = rt::mono_ns();
  const int64_t start_realtime = rt::realtime_ns();
  int64_t next = start;
  const int64_t end = opt.duration_s > 0 ? start + static_cast<int64_t>(opt.duration_s * 1e9) : INT64_MAX;
  // Cycle k: the watchdog, the device's step, the samples out. False once the loop is over (the
  // duration ended, the device finished). A cycle whose EMG went out ahead (Device::next_emg) is
  // run even after a stop request or the end of the duration, so every published EMG frame has
  // its joint state; it runs with the newest command there is.
  auto cycle = [&](uint64_t k) -> bool {
    const int64_t now = rt::mono_ns();
    if (now > end && emg_sent_ahead != k) return false;
    if (device.finished()) {
      device_stopped = true;
      return false;
    }

    TimedCommand tc{};
    const bool have_command = latest_command.load(tc);
    TimedSafety ts{};
    const bool have_safety = latest_safety.load(ts);
    if (have_command && tc.command.source_seq == k - 1) ++commands_applied;

    // Lock-step: the age of an input answering sample `seq` is counted in cycles (how many
    // samples it is behind), not in host time, so a host that descheduled the device between two
    // steps cannot trip the watchdog or drop a set point and change the run; one answering the
    // previous sample is fresh.
    auto lockstep_age_ns = [&](uint64_t seq) {
      return static_cast<int64_t>((k - 1) - std::min(k - 1, seq)) * opt.period_ns;
    };
    WatchdogInput wi;
    wi.now_ns = now;
    wi.have_command = have_command;
    wi.command_arrival_ns =
        opt.lockstep && have_command ? now - lockstep_age_ns(tc.command.source_seq) : tc.arrival_ns;
    wi.motor_mode = tc.command.motor_mode;
    wi.torque_ref_nm = tc.command.torque_ref_nm;
    wi.have_safety_state = have_safety;
    wi.safety_arrival_ns = ts.arrival_ns;
    wi.safety_level = ts.level;
    wi.started_ns = start;
    const WatchdogOutput wo = evaluate(opt.watchdog, wi);
    if (have_command && !(wo.trips & (kTripNoCommand | kTripCommandInvalid)))
      last_valid_command_ns = tc.arrival_ns;
    if (wo.trips != last_trips) {
      trip_log.add({static_cast<double>(now - start) * 1e-9, wo.trips,
                    last_valid_command_ns ? static_cast<double>(now - last_valid_command_ns) * 1e-6 : -1.0,
                    k});
      last_trips = wo.trips;
    }

    Command command{wo.motor_on, wo.torque_ref_nm, false, {}};
    TimedSetpoint tsp{};
    const bool have_setpoint = latest_setpoint.load(tsp);
    const int64_t setpoint_age_ns = opt.lockstep ? lockstep_age_ns(tsp.setpoint.source_seq) : now - tsp.arrival_ns;
    if (have_setpoint && setpoint_age_ns <= opt.stiffness_timeout_ns) {
      command.have_stiffness = true;
      command.stiffness = tsp.setpoint;
    }
    device.cycle(command, joint, emg);
    // Tracking of the controllers that generate a reference trajectory: admittance (2), rbfaac (3),
    // fixed-aac (4) (IDL ActuatorCommand::controller_mode).
    const uint8_t cm = tc.command.controller_mode;
    if (wo.motor_on && cm >= 2 && cm <= 4 && std::isfinite(joint.knee_angle_rad)) {
      const double err = tc.command.reference_angle_rad - joint.knee_angle_rad;
      tracking_sq_sum += err * err;
      ++tracking_n;
    }
    if (!wo.motor_on) joint.flags |= exo_kJointMotorOff;
    if (wo.trips & (kTripNoCommand | kTripEStop | kTripSupervisorLost | kTripCommandInvalid))
      joint.flags |= exo_kJointWatchdogTripped;
    if (wo.trips & kTripCommandInvalid) joint.flags |= exo_kJointCommandRejected;
    joint.applied_command_seq = have_command ? tc.command.source_seq : 0;
    joint.applied_command_latency_ns = have_command ? tc.arrival_ns - tc.command.source_stamp_ns : 0;

    const int64_t stamp = rt::mono_ns();
    joint.source_seq = k;
    joint.source_stamp_ns = stamp;
    emg.source_seq = k;
    emg.source_stamp_ns = stamp;
    published_seq.store(k, std::memory_order_release);
    // The EMG first: the estimate made from it is the longer way to the controller, which
    // answers the joint state once both have arrived. In lock-step, a device that makes the
    // next cycle's EMG ahead sends it right after this joint state, so the next estimate is made
    // while the controller answers this sample.
    if (emg_sent_ahead != k) emg_writer.write(emg);
    joint_writer.write(joint);
    if (opt.lockstep && !rt::Service::stop_requested() && device.next_emg(next_emg)) {
      next_emg.source_seq = k + 1;
      next_emg.source_stamp_ns = rt::mono_ns();
      emg_writer.write(next_emg);
      emg_sent_ahead = k + 1;
    }
    svc.stats().compute.record_ns(rt::mono_ns() - now);
    svc.stats().cycles.fetch_add(1, std::memory_order_relaxed);
    return true;
  };

  if (opt.lockstep) {
    // Lock-step: cycle k runs in the command listener as soon as the command answering k - 1
    // arrives (one wake-up less per cycle than handing over to this thread, and a wake-up is
    // most of a cycle's cost here). This thread runs cycle 1, a cycle whose command did not come
    // within the lock-step timeout, and the end of the loop.
    lockstep_step = [&] {
      const uint64_t k = lockstep_next;
      if ((rt::Service::stop_requested() && emg_sent_ahead != k) || !cycle(k)) {
        lockstep_running = false;
        step_cv.notify_one();
        return;
      }
      ++lockstep_next;
      lockstep_last_ns = rt::mono_ns();
    };
    std::unique_lock lk(step_mu);
    // Every peer is active and matched by now (wait_until_ready): a planner's set points are
    // matched if the run has one.
    lockstep_awaits_setpoints = setpoint_reader.raw().matched_writers() > 0;
    if (lockstep_awaits_setpoints) lockstep_setpoints_awaited_from = 1;
    lockstep_running = true;
    lockstep_step();
    while (lockstep_running) {
      const int64_t waited = rt::mono_ns() - lockstep_last_ns;
      if (rt::Service::stop_requested() || waited >= opt.lockstep_timeout_ns) {
        if (!rt::Service::stop_requested()) ++lockstep_timeouts;
        lockstep_step();
        continue;
      }
      // Woken only at the end of the loop: a cycle run by the listener does not notify.
      step_cv.wait_for(lk, std::chrono::nanoseconds(std::min<int64_t>(opt.lockstep_timeout_ns - waited, 20'000'000)));
    }
  } else {
    for (uint64_t k = 1; !rt::Service::stop_requested(); ++k) {
      if (device.paced()) {
        if (!device.wait_cycle(opt.paced_timeout_ns)) {
          device_stopped = true;
          break;
        }
        // Lateness of a paced loop: how far the sample's arrival is from the nominal period.
        const int64_t woke = rt::mono_ns();
        if (k > 1) svc.stats().lateness.record_ns(std::max<int64_t>(0, (woke - last_wake) - opt.period_ns));
        last_wake = woke;
      } else {
        next += opt.period_ns;
        rt::sleep_until_mono(next);
        const int64_t woke = rt::mono_ns();
        svc.stats().lateness.record_ns(woke - next);
        if (woke - next > 50 * opt.period_ns) next = woke;  // after a stall, do not burst to catch up
      }
      if (!cycle(k)) break;
    }
  }
  const double duration_s = static_cast<double>(rt::mono_ns() - start) * 1e-9;

  nlohmann::json trips = nlohmann::json::array();
  for (size_t i = 0; i < trip_log.count; ++i) {
    const auto& e = trip_log.entries[i];
    char buf[128];
    trips.push_back({{"time_s", e.time_s},
                     {"cycle", e.cycle},
                     {"trips", describe_trips(e.trips, buf, sizeof buf)},
                     {"motor_on", (e.trips & ~kTripControlledStop) == 0},
                     {"ms_since_last_valid_command", e.ms_since_last_command}});
  }
  const uint64_t cycles = svc.stats().cycles.load();
  return {{"device", {{"duration_s", duration_s},
                      {"loop_start_realtime_ns", start_realtime},
                      {"cycles", cycles},
                      {"mode", opt.lockstep ? "lockstep" : "realtime"},
                      {"commands_applied", commands_applied},
                      {"commands_received", commands_received.load()},
                      {"commands_in_time", commands_early.load()},
                      {"stiffness_setpoints_received", setpoints_received.load()},
                      {"lockstep_timeouts", lockstep_timeouts},
                      {"lockstep_setpoints_awaited_from_cycle", lockstep_setpoints_awaited_from},
                      {"paced", device.paced()},
                      {"stopped_by_device", device_stopped},
                      {"e2e_latency_us", {{"p50", e2e.quantile_us(0.5)},
                                          {"p99", e2e.quantile_us(0.99)},
                                          {"max", static_cast<double>(e2e.max_ns()) / 1000.0},
                                          {"mean", e2e.mean_us()},
                                          {"count", e2e.count()}}},
                      {"tracking_rmse_deg", tracking_n ? std::sqrt(tracking_sq_sum / static_cast<double>(tracking_n)) * 180.0 / M_PI : 0.0},
                      {"tracking_samples", tracking_n},
                      {"watchdog", {{"command_timeout_ms", static_cast<double>(opt.watchdog.command_timeout_ns) * 1e-6},
                                    {"supervisor_timeout_ms", static_cast<double>(opt.watchdog.supervisor_timeout_ns) * 1e-6},
                                    {"transitions", trips},
                                    {"transitions_dropped", trip_log.dropped}}}}}};
}

}  // namespace exo::device
