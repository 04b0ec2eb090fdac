// Shared by the safety tests: the stack's policy built in code (the same values as
// deploy/safety-policy.yaml, which safety_policy_yaml_test pins), and a harness that plays a
// healthy 1 kHz stack with synthetic time so each test can break one thing.
#pragma once

#include <cstdint>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include "exo/safety/supervisor.hpp"

namespace exo::safety {
// Readable levels in GoogleTest failure messages.
inline void PrintTo(Level level, std::ostream* os) { *os << to_string(level); }
}  // namespace exo::safety

namespace exo::safety::test {

constexpr int64_t ms(int64_t v) { return v * kNsPerMs; }

inline Policy stack_policy() {
  Policy p;
  p.streams = {{"exo/joint_state", "exo-sim"},
               {"emg/raw", "exo-sim"},
               {"human/estimate", "emg-inference"},
               {"exo/actuator_command", "controller"}};
  p.services = {{"exo-sim"}, {"emg-inference"}, {"controller"}};
  return p;
}

inline std::vector<Event> drain(Supervisor& s) {
  std::vector<Event> out;
  Event e;
  while (s.pop_event(e)) out.push_back(e);
  return out;
}

inline bool contains(std::string_view text, std::string_view part) { return text.find(part) != std::string_view::npos; }

// A healthy stack, one step a millisecond: every enabled stream delivers a sample (and its
// check), every enabled service a heartbeat each 100 ms, then the supervisor ticks. A disabled
// stream that had started gets a DDS deadline miss each millisecond, as a reader would report.
class Harness {
 public:
  explicit Harness(const Policy& policy = stack_policy())
      : sup(policy),
        stream_on(policy.streams.size(), true),
        service_on(policy.services.size(), true),
        lifecycle(policy.services.size(), static_cast<uint8_t>(Lifecycle::Active)),
        seq_(policy.streams.size(), 0),
        started_(policy.streams.size(), false) {
    joint_ = sup.stream_index(policy.joint_state.topic);
    estimate_ = sup.stream_index(policy.estimate.topic);
    command_ = sup.stream_index(policy.command.topic);
    sup.start(0);
  }

  void step() {
    now += ms(1);
    for (int k = 0; k < sup.stream_count(); ++k) {
      const auto i = static_cast<std::size_t>(k);
      if (!stream_on[i]) {
        if (started_[i] && dds_deadlines) sup.on_deadline_missed(k, now);
        continue;
      }
      started_[i] = true;
      sup.on_sample(k, now, ++seq_[i]);
      if (k == joint_) sup.check_joint_state(joint, now);
      if (k == estimate_) sup.check_estimate(validity_flags, now);
      if (k == command_) sup.check_command(torque_ref_nm, motor_on, now);
    }
    if ((now - ms(1)) % ms(100) == 0) {
      for (int v = 0; v < sup.service_count(); ++v) {
        const auto i = static_cast<std::size_t>(v);
        if (service_on[i]) sup.on_heartbeat(v, now, lifecycle[i]);
      }
    }
    sup.tick(now);
  }
  void run_ms(int64_t n) {
    for (int64_t i = 0; i < n; ++i) step();
  }
  void run_until(int64_t t_ns) {
    while (now < t_ns) step();
  }
  void stream(std::string_view topic, bool on) { stream_on[static_cast<std::size_t>(sup.stream_index(topic))] = on; }
  void service(std::string_view name, bool on) {
    service_on[static_cast<std::size_t>(sup.service_index(name))] = on;
  }

  Supervisor sup;
  int64_t now = 0;
  bool dds_deadlines = true;
  std::vector<bool> stream_on;
  std::vector<bool> service_on;
  std::vector<uint8_t> lifecycle;
  JointSample joint{deg_to_rad(60.0), 0.0, 0.0};
  uint32_t validity_flags = 0;  // HumanEstimate.validity: 0 = valid
  double torque_ref_nm = 0.0;
  bool motor_on = false;

 private:
  std::vector<uint64_t> seq_;
  std::vector<bool> started_;
  int joint_ = -1, estimate_ = -1, command_ = -1;
};

}  // namespace exo::safety::test
