#include "client.hpp"

#include <unistd.h>

#include <chrono>
#include <stdexcept>
#include <thread>

#include "exo/runtime/clock.hpp"
#include "exo/runtime/service.hpp"

namespace exo::ctl {

const char* level_name(uint8_t level) {
  switch (level) {
    case exo_kLevelOk: return "ok";
    case exo_kLevelWarning: return "warning";
    case exo_kLevelControlledStop: return "controlled-stop";
    case exo_kLevelEStop: return "e-stop";
    default: return "?";
  }
}

const char* lifecycle_name(uint8_t state) {
  switch (state) {
    case exo_kLifecycleUnconfigured: return "unconfigured";
    case exo_kLifecycleInactive: return "inactive";
    case exo_kLifecycleActive: return "active";
    case exo_kLifecycleFinalized: return "finalized";
    case exo_kLifecycleError: return "error";
    default: return "?";
  }
}

Client::Client(const ClientOptions& o) {
  const std::string qos_path = o.qos_path.empty() ? rt::find_deploy_file("qos.yaml") : o.qos_path;
  if (qos_path.empty()) throw std::runtime_error("no QoS profile found: pass --qos deploy/qos.yaml");
  std::vector<std::string> errors;
  auto profile = rt::QosProfile::load(qos_path, errors);
  if (!profile) {
    std::string msg = "invalid QoS profile:";
    for (const auto& e : errors) msg += "\n  " + e;
    throw std::runtime_error(msg);
  }
  profile_ = std::move(*profile);
  auto vendor = rt::parse_vendor(o.vendor);
  if (!vendor) throw std::runtime_error("--dds '" + o.vendor + "': expected cyclone or fastdds");
  rt::DiscoveryConfig d = o.discovery;
  all_devices_ = o.all_devices;
  device_ = o.device;
  if (o.all_devices) d.partitions = {"", "*"};  // the default partition, and every named one
  else if (!o.device.empty()) d.partitions = {o.device};
  participant_ = rt::Participant::create(*vendor, o.domain, d);
  auto& p = *participant_;
  status_reader_ = rt::make_reader<exo_ServiceStatus>(
      p, rt::topics::kServiceStatus, profile_.topic(rt::topics::kServiceStatus).qos,
      [this](const exo_ServiceStatus& s, const rt::SampleMeta&) {
        std::lock_guard lk(mu_);
        statuses_[all_devices_ && s.device[0] ? std::string(s.device) + "/" + s.name : std::string(s.name)] = s;
      });
  safety_reader_ = rt::make_reader<exo_SafetyState>(
      p, rt::topics::kSafetyState, profile_.topic(rt::topics::kSafetyState).qos,
      [this](const exo_SafetyState& s, const rt::SampleMeta&) {
        std::lock_guard lk(mu_);
        safety_[s.device] = s;
      });
  event_reader_ = rt::make_reader<exo_SafetyEvent>(
      p, rt::topics::kSafetyEvents, profile_.topic(rt::topics::kSafetyEvents).qos,
      [this](const exo_SafetyEvent& e, const rt::SampleMeta&) {
        std::lock_guard lk(mu_);
        events_.push_back({e, rt::realtime_ns()});
      });
  reply_reader_ = rt::make_reader<exo_CommandReply>(
      p, rt::topics::kOperatorReply, profile_.topic(rt::topics::kOperatorReply).qos,
      [this](const exo_CommandReply& r, const rt::SampleMeta&) {
        std::lock_guard lk(mu_);
        replies_[r.request_id] = r;
      });
  command_writer_ = rt::make_writer<exo_OperatorCommand>(p, rt::topics::kOperatorCommand,
                                                         profile_.topic(rt::topics::kOperatorCommand).qos);
}

Client::~Client() = default;

std::map<std::string, exo_ServiceStatus> Client::statuses() const {
  std::lock_guard lk(mu_);
  return statuses_;
}

bool Client::safety_state(exo_SafetyState& out) const {
  std::lock_guard lk(mu_);
  auto it = safety_.find(device_);
  if (it == safety_.end() && all_devices_ && safety_.size() == 1) it = safety_.begin();
  if (it == safety_.end()) return false;
  out = it->second;
  return true;
}

std::map<std::string, exo_SafetyState> Client::safety_states() const {
  std::lock_guard lk(mu_);
  return safety_;
}

std::vector<ReceivedEvent> Client::events() const {
  std::lock_guard lk(mu_);
  return events_;
}

bool Client::send(exo_OperatorCommand cmd, double timeout_s, exo_CommandReply& reply, std::string& reason) {
  const int64_t deadline = rt::mono_ns() + static_cast<int64_t>(timeout_s * 1e9);
  // Volatile and reliable: a command reaches the readers matched when it is written, so wait for
  // the responders' endpoints first.
  while (command_writer_.raw().matched_readers() < 1 || reply_reader_.raw().matched_writers() < 1) {
    if (rt::mono_ns() > deadline) {
      reason = device_.empty()
                   ? "no service on this DDS domain listens to operator commands (is the stack running, same --domain? "
                     "a device of a fleet needs --device ID)"
                   : "no service of device " + device_ + " on this DDS domain listens to operator commands (is it running, "
                     "same --domain and --device?)";
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  // Let the other endpoints of a just-discovered peer match too.
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  cmd.request_id = (static_cast<uint64_t>(getpid()) << 32) ^ static_cast<uint64_t>(rt::realtime_ns());
  cmd.stamp_ns = rt::realtime_ns();
  if (!command_writer_.write(cmd)) {
    reason = "the middleware refused the command";
    return false;
  }
  while (rt::mono_ns() < deadline) {
    {
      std::lock_guard lk(mu_);
      auto it = replies_.find(cmd.request_id);
      if (it != replies_.end()) {
        reply = it->second;
        return true;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  reason = "no reply within " + std::to_string(timeout_s) + " s";
  return false;
}

}  // namespace exo::ctl
