// What exoctl's commands share: a DDS participant on the domain with the QoS profile, that
// listens to heartbeats, safety state and events like any observer (so it works from any host).
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "exo/runtime/dds.hpp"
#include "exo/runtime/messages.hpp"
#include "exo/runtime/qos_profile.hpp"

namespace exo::ctl {

struct ClientOptions {
  uint32_t domain = 0;
  std::string vendor = "cyclone";
  std::string qos_path;
  rt::DiscoveryConfig discovery;
  // The device (fleet member) whose services, safety and commands this client sees: its DDS
  // partition; "" for a lone device. all_devices: every device's heartbeats (keyed "device/name"),
  // safety states and events (for `exoctl status` and `monitor` without --device).
  std::string device;
  bool all_devices = false;
};

struct ReceivedEvent {
  exo_SafetyEvent event;
  int64_t received_realtime_ns;
};

class Client {
 public:
  explicit Client(const ClientOptions& options);
  ~Client();

  // By service name (by "device/name" with all_devices).
  std::map<std::string, exo_ServiceStatus> statuses() const;
  // The safety state of this client's device; with all_devices, the lone device's, else that of
  // the only device seen.
  bool safety_state(exo_SafetyState& out) const;
  // Every device's safety state, by device id ("" for a lone device).
  std::map<std::string, exo_SafetyState> safety_states() const;
  std::vector<ReceivedEvent> events() const;
  // Sends an operator command and waits for the reply with its request id.
  // Returns false (with `reason` saying why) if nobody answered in time.
  bool send(exo_OperatorCommand cmd, double timeout_s, exo_CommandReply& reply, std::string& reason);

 private:
  bool all_devices_ = false;
  std::string device_;
  rt::QosProfile profile_;
  std::unique_ptr<rt::Participant> participant_;
  mutable std::mutex mu_;
  std::map<std::string, exo_ServiceStatus> statuses_;
  std::map<std::string, exo_SafetyState> safety_;
  std::vector<ReceivedEvent> events_;
  std::map<uint64_t, exo_CommandReply> replies_;
  rt::Reader<exo_ServiceStatus> status_reader_;
  rt::Reader<exo_SafetyState> safety_reader_;
  rt::Reader<exo_SafetyEvent> event_reader_;
  rt::Reader<exo_CommandReply> reply_reader_;
  rt::Writer<exo_OperatorCommand> command_writer_;
};

const char* level_name(uint8_t level);
const char* lifecycle_name(uint8_t state);

}  // namespace exo::ctl
