// The frame every service process shares: common command-line options, the DDS participant with
// the QoS profile, the heartbeat (service/status) with loop statistics, waiting for peers, the
// lifecycle, signals, and the statistics file exoctl merges into the run report.
//
// Lifecycle (after ros2_control): unconfigured -> inactive (configured, waiting for peers) ->
// active -> finalized, or error. It is published in every heartbeat.
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "exo/runtime/cycle_monitor.hpp"
#include "exo/runtime/dds.hpp"
#include "exo/runtime/messages.hpp"
#include "exo/runtime/qos_profile.hpp"

namespace exo::rt {

struct CommonOptions {
  std::string name;                  // instance name, unique on the domain
  std::string vendor = "cyclone";
  uint32_t domain = 0;
  std::string qos_path;              // default: deploy/qos.yaml found from the executable
  std::vector<std::string> peers;    // services that must be active before this one starts
  double startup_timeout_s = 30.0;
  std::string stats_out;             // JSON statistics written at exit
  std::vector<std::string> params;   // key=value, service-specific
  std::string host;                  // default: gethostname()
  std::string interface_name = "lo";
  std::vector<std::string> dds_peers = {"127.0.0.1"};
  bool dds_multicast = false;
  std::string dds_discovery_server;  // ADDRESS:PORT of a Fast DDS discovery server (Fast DDS only)
  std::string device;                // the fleet member this service serves: its DDS partition
  int rt_priority = 0;               // SCHED_FIFO priority for the loop thread; 0 = normal
  double heartbeat_hz = 10.0;
  // The run is in lock-step (exoctl says so when its device runs lock-step): the plant waits for
  // every process, so the wall clock says nothing about a 1 kHz stream and its topics carry no
  // DDS deadline. Every process of a run must agree (a deadline offered must be requested too).
  bool lockstep = false;
};

// Registers the common options on a CLI11 app.
void add_common_options(CLI::App& app, CommonOptions& o);

// The command line every service's main() starts with: the common options, --check-config, and
// whatever the service adds to `app` before parse().
struct ServiceCommandLine {
  explicit ServiceCommandLine(const std::string& description);
  // Parses and sets up logging; returns -1 to go on, or the exit code to return at once
  // (help, or an unknown or malformed option, reported by CLI11).
  int parse(int argc, char** argv, const std::string& default_name);
  CLI::App app;
  CommonOptions common;
  bool check_only = false;
};

// Prints every configuration error, prefixed by the service's name; returns exit code 2.
int report_config_errors(const std::string& service, const std::vector<std::string>& errors);

// Parses `key=value` strings; every malformed entry or unknown key (if `known` is not empty) is
// an error in words.
std::map<std::string, std::string> parse_params(const std::vector<std::string>& params,
                                                const std::vector<std::string>& known,
                                                std::vector<std::string>& errors);

// A library's parameters from the service's `-p key=value` options: `from_config` is the
// library's params_from_config(); the result's validate() is applied too. On any error, prints
// them all and returns nullopt.
template <class FromConfig>
auto load_library_params(const CommonOptions& o, FromConfig from_config)
    -> decltype(from_config(std::map<std::string, std::string>{}, std::declval<std::vector<std::string>&>())) {
  std::vector<std::string> errors;
  const auto kv = parse_params(o.params, {}, errors);
  auto params = from_config(kv, errors);
  if (params)
    for (const auto& e : params->validate()) errors.push_back(e);
  if (!errors.empty() || !params) {
    report_config_errors(o.name, errors);
    return std::nullopt;
  }
  return params;
}

// Finds deploy/<file> from the executable's location (build/bin/.. -> source tree) or the working
// directory; returns the path or an empty string.
std::string find_deploy_file(const std::string& file);

// Loop statistics of the service's 1 kHz work, written from the loop, read by the heartbeat.
struct LoopStats {
  std::atomic<uint64_t> cycles{0};
  LatencyHistogram lateness;  // wake-up lateness of a timed loop
  LatencyHistogram compute;   // time spent in one cycle's work
};

// The 1 kHz topics a service's status says it reads (its comma-separated `inputs`).
std::vector<std::string> status_inputs(const exo_ServiceStatus& s);

struct PeerInfo {
  std::string host, vendor;
  int32_t pid = 0;
  uint8_t lifecycle = 0;
  int64_t last_seen_mono_ns = 0;
  exo_ServiceStatus last{};
};

class Service {
 public:
  // Loads the profile and creates the participant; throws std::runtime_error with a clear
  // message on any configuration error.
  Service(std::string kind, CommonOptions options);
  ~Service();
  Service(const Service&) = delete;
  Service& operator=(const Service&) = delete;

  const std::string& name() const { return opt_.name; }
  const std::string& kind() const { return kind_; }
  const CommonOptions& options() const { return opt_; }
  Vendor vendor() const { return vendor_; }
  Participant& dds() { return *participant_; }
  const QosProfile& qos() const { return profile_; }
  LoopStats& stats() { return stats_; }

  template <class T>
  Writer<T> writer(const char* topic, bool required = true) {
    const TopicProfile& tp = checked_topic(topic, MessageType<T>::descriptor());
    Writer<T> w = make_writer<T>(*participant_, topic, tp.qos);
    if (required) required_writers_.push_back(&w.raw());
    if (tp.qos.period_ns > 0) stream_writers_.push_back(&w.raw());
    return w;
  }
  template <class T>
  Reader<T> reader(const char* topic, std::function<void(const T&, const SampleMeta&)> cb,
                   ReaderCallbacks events = {}, bool required = true) {
    const TopicProfile& tp = checked_topic(topic, MessageType<T>::descriptor());
    Reader<T> r = make_reader<T>(*participant_, topic, tp.qos, std::move(cb), std::move(events));
    readers_.push_back(r.raw().telemetry());
    if (required) required_readers_.push_back(&r.raw());
    if (tp.qos.period_ns > 0) add_stream_input(topic);
    return r;
  }

  void set_lifecycle(uint8_t state);
  uint8_t lifecycle() const { return lifecycle_.load(); }
  void set_detail(const std::string& detail);
  // Called by the heartbeat thread at every beat to make the detail text, so that a 1 kHz loop
  // only publishes counters (atomics) and never formats, allocates or locks.
  void set_detail_provider(std::function<std::string()> provider);

  // Starts the heartbeat thread (service/status at heartbeat_hz).
  void start_heartbeat();
  // Waits until every required endpoint is matched, goes active, then waits until every peer in
  // --peers reports active. Returns false (and logs which are missing) after the start-up
  // timeout or when a stop was requested.
  bool wait_until_ready();
  // Every heartbeat seen so far, by service name.
  std::map<std::string, PeerInfo> peers() const;

  static bool stop_requested();
  static void request_stop();
  // Installs SIGINT/SIGTERM handlers that request a stop.
  static void install_signal_handlers();
  // Tries SCHED_FIFO at options().rt_priority for the calling thread and mlockall; returns what
  // was granted in words.
  std::string apply_realtime();

  // Writes the statistics file (if --stats-out was given): common fields plus `extra`.
  void write_stats(const nlohmann::json& extra);
  nlohmann::json reader_stats() const;

 private:
  const TopicProfile& checked_topic(const char* topic, const dds_topic_descriptor_t& type) const;
  void heartbeat_loop();
  bool endpoints_matched(std::string& missing) const;
  void add_stream_input(const std::string& topic);
  // The 1 kHz writers not yet matched by every active peer of this device that reads their
  // topic (the peers say which in their status), in words; empty when all are.
  std::string stream_readers_missing() const;

  std::string kind_;
  CommonOptions opt_;
  Vendor vendor_ = Vendor::Cyclone;
  QosProfile profile_;
  std::unique_ptr<Participant> participant_;
  LoopStats stats_;
  std::atomic<uint8_t> lifecycle_{exo_kLifecycleUnconfigured};
  mutable std::mutex mu_;  // heartbeat bookkeeping only: never taken on the 1 kHz path
  std::string detail_;
  std::function<std::string()> detail_provider_;
  std::map<std::string, PeerInfo> peers_;
  std::vector<std::shared_ptr<const ReaderTelemetry>> readers_;
  std::vector<RawReader*> required_readers_;
  std::vector<RawWriter*> required_writers_;
  std::vector<RawWriter*> stream_writers_;  // the 1 kHz ones, required or not
  std::string stream_inputs_;  // the 1 kHz topics read, each once, as the status's `inputs` (under mu_)
  Writer<exo_ServiceStatus> status_writer_;
  Reader<exo_ServiceStatus> status_reader_;
  std::thread heartbeat_;
  std::mutex heartbeat_mu_;  // the heartbeat thread's sleep only
  std::condition_variable heartbeat_cv_;
  bool heartbeat_stop_ = false;
  int64_t start_mono_ns_ = 0;
};

}  // namespace exo::rt
