#include "exo/runtime/service.hpp"

#include <sched.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <set>
#include <stdexcept>
#include <string_view>

#include "exo/runtime/clock.hpp"
#include "exo/runtime/log.hpp"

namespace exo::rt {
namespace {

std::atomic<bool> g_stop{false};

void on_signal(int) { g_stop.store(true); }

std::string hostname() {
  char buf[256] = {};
  gethostname(buf, sizeof buf - 1);
  return buf;
}

double cpu_seconds() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
         static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) * 1e-6;
}

}  // namespace

void add_common_options(CLI::App& app, CommonOptions& o) {
  app.add_option("--name", o.name, "instance name, unique on the DDS domain");
  app.add_option("--dds", o.vendor, "DDS vendor of this process")
      ->check(CLI::IsMember({"cyclone", "fastdds"}));
  app.add_option("--domain", o.domain, "DDS domain id")->check(CLI::Range(0, 230));
  app.add_option("--qos", o.qos_path, "QoS profile (default: deploy/qos.yaml)");
  app.add_option("--peers", o.peers, "services that must be active before this one starts")
      ->delimiter(',');
  app.add_option("--startup-timeout", o.startup_timeout_s, "seconds to wait for peers")
      ->check(CLI::PositiveNumber);
  app.add_option("--stats-out", o.stats_out, "write statistics as JSON here at exit");
  app.add_option("--param,-p", o.params, "service parameter key=value (repeatable)");
  app.add_option("--host", o.host, "host name reported in heartbeats");
  app.add_option("--iface", o.interface_name, "network interface for DDS");
  app.add_option("--dds-peers", o.dds_peers, "unicast discovery peers")->delimiter(',');
  app.add_flag("--dds-multicast", o.dds_multicast, "discover by multicast too (where the network has it)");
  app.add_option("--device", o.device, "the device (fleet member) this service serves: its DDS partition")
      ->check(device_id_problem);
  app.add_option("--dds-discovery-server", o.dds_discovery_server,
                 "ADDRESS:PORT of a Fast DDS discovery server (a Fast DDS service becomes its client)")
      ->check([](const std::string& s) {
        try {
          parse_server_address(s);
          return std::string();
        } catch (const std::invalid_argument& e) {
          return std::string(e.what());
        }
      });
  app.add_option("--rt-priority", o.rt_priority, "SCHED_FIFO priority of the loop (0 = off)")
      ->check(CLI::Range(0, 98));
  app.add_option("--heartbeat-hz", o.heartbeat_hz, "heartbeat rate")->check(CLI::Range(0.5, 100.0));
  app.add_flag("--lockstep", o.lockstep,
               "the run is in lock-step: the 1 kHz streams carry no DDS deadline (every process of the run must "
               "say so)");
}

ServiceCommandLine::ServiceCommandLine(const std::string& description) : app(description) {
  add_common_options(app, common);
  app.add_flag("--check-config", check_only, "validate the configuration and exit");
}

int ServiceCommandLine::parse(int argc, char** argv, const std::string& default_name) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  if (common.name.empty()) common.name = default_name;
  init_logging(common.name);
  return -1;
}

int report_config_errors(const std::string& service, const std::vector<std::string>& errors) {
  for (const auto& e : errors) std::cerr << service << ": " << e << "\n";
  return 2;
}

std::map<std::string, std::string> parse_params(const std::vector<std::string>& params,
                                                const std::vector<std::string>& known,
                                                std::vector<std::string>& errors) {
  std::map<std::string, std::string> out;
  const std::set<std::string> allowed(known.begin(), known.end());
  for (const auto& p : params) {
    const auto eq = p.find('=');
    if (eq == std::string::npos || eq == 0) {
      errors.push_back("parameter '" + p + "': expected key=value");
      continue;
    }
    std::string key = p.substr(0, eq);
    if (!allowed.empty() && !allowed.count(key)) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      errors.push_back("unknown parameter '" + key + "' (known: " + list + ")");
      continue;
    }
    out[key] = p.substr(eq + 1);
  }
  return out;
}

std::string find_deploy_file(const std::string& file) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  std::vector<fs::path> candidates;
  if (!ec) {
    // build/bin/<exe> -> <source>/deploy, via the CMake cache's record of the source directory.
    const fs::path build = exe.parent_path().parent_path();
    std::ifstream cache(build / "CMakeCache.txt");
    std::string line;
    const std::string key = "exo_stack_SOURCE_DIR:STATIC=";
    while (std::getline(cache, line))
      if (line.rfind(key, 0) == 0) candidates.push_back(fs::path(line.substr(key.size())) / "deploy" / file);
    candidates.push_back(build.parent_path() / "deploy" / file);
    candidates.push_back(exe.parent_path().parent_path() / "share" / "exo" / file);
  }
  candidates.push_back(fs::current_path(ec) / "deploy" / file);
  for (const auto& c : candidates)
    if (fs::exists(c, ec)) return c.string();
  return {};
}

Service::Service(std::string kind, CommonOptions options) : kind_(std::move(kind)), opt_(std::move(options)) {
  start_mono_ns_ = mono_ns();
  if (opt_.name.empty()) opt_.name = kind_;
  if (opt_.host.empty()) opt_.host = hostname();
  if (opt_.name.size() > 31) throw std::runtime_error("--name '" + opt_.name + "': at most 31 characters");
  auto v = parse_vendor(opt_.vendor);
  if (!v) throw std::runtime_error("--dds '" + opt_.vendor + "': expected cyclone or fastdds");
  vendor_ = *v;
  if (!opt_.dds_discovery_server.empty() && vendor_ != Vendor::FastDds)
    throw std::runtime_error("--dds-discovery-server " + opt_.dds_discovery_server +
                             ": a Fast DDS discovery server serves Fast DDS participants only (this service runs --dds " + opt_.vendor + ")");
  if (opt_.qos_path.empty()) opt_.qos_path = find_deploy_file("qos.yaml");
  if (opt_.qos_path.empty()) throw std::runtime_error("no QoS profile: pass --qos deploy/qos.yaml");
  std::vector<std::string> errors;
  auto profile = QosProfile::load(opt_.qos_path, errors);
  if (!profile) {
    std::string msg = "invalid QoS profile:";
    for (const auto& e : errors) msg += "\n  " + e;
    throw std::runtime_error(msg);
  }
  profile_ = std::move(*profile);
  if (opt_.lockstep) profile_.remove_stream_deadlines();
  DiscoveryConfig d;
  d.interface_name = opt_.interface_name;
  d.peers = opt_.dds_peers;
  d.multicast = opt_.dds_multicast;
  d.discovery_server = opt_.dds_discovery_server;
  if (!opt_.device.empty()) d.partitions = {opt_.device};
  participant_ = Participant::create(vendor_, opt_.domain, d);
  status_writer_ = make_writer<exo_ServiceStatus>(*participant_, topics::kServiceStatus,
                                                  checked_topic(topics::kServiceStatus, exo_ServiceStatus_desc).qos);
  status_reader_ = make_reader<exo_ServiceStatus>(
      *participant_, topics::kServiceStatus, profile_.topic(topics::kServiceStatus).qos,
      [this](const exo_ServiceStatus& s, const SampleMeta& m) {
        std::lock_guard lk(mu_);
        PeerInfo& p = peers_[s.name];
        p.host = s.host;
        p.vendor = s.vendor;
        p.pid = s.pid;
        p.lifecycle = s.lifecycle;
        p.last_seen_mono_ns = m.received_mono_ns;
        p.last = s;
      });
  set_lifecycle(exo_kLifecycleInactive);
}

Service::~Service() {
  {
    std::lock_guard lk(heartbeat_mu_);
    heartbeat_stop_ = true;
  }
  heartbeat_cv_.notify_all();
  if (heartbeat_.joinable()) heartbeat_.join();
  // A last heartbeat says the service finished cleanly (not lost).
  lifecycle_.store(exo_kLifecycleFinalized);
}

const TopicProfile& Service::checked_topic(const char* topic, const dds_topic_descriptor_t& type) const {
  const TopicProfile& tp = profile_.topic(topic);
  if (tp.type_name != type.m_typename)
    throw std::runtime_error(profile_.source() + ": topic '" + topic + "' is declared with type " +
                             tp.type_name + " but the service uses " + type.m_typename);
  return tp;
}

void Service::set_lifecycle(uint8_t state) { lifecycle_.store(state); }

void Service::set_detail(const std::string& detail) {
  std::lock_guard lk(mu_);
  detail_ = detail;
}

void Service::set_detail_provider(std::function<std::string()> provider) {
  std::lock_guard lk(mu_);
  detail_provider_ = std::move(provider);
}

std::map<std::string, PeerInfo> Service::peers() const {
  std::lock_guard lk(mu_);
  return peers_;
}

void Service::start_heartbeat() {
  if (heartbeat_.joinable()) return;
  heartbeat_ = std::thread([this] { heartbeat_loop(); });
}

void Service::heartbeat_loop() {
  const auto period_ns = static_cast<int64_t>(1e9 / opt_.heartbeat_hz);
  int64_t next = mono_ns();
  uint64_t last_cycles = 0;
  double last_cpu = cpu_seconds();
  int64_t last_t = next;
  exo_ServiceStatus s{};
  set_string(s.device, opt_.device);
  set_string(s.name, opt_.name);
  set_string(s.host, opt_.host);
  set_string(s.vendor, vendor_name(vendor_));
  s.pid = static_cast<int32_t>(getpid());
  for (bool last = false;; ) {
    const int64_t now = mono_ns();
    const double dt = static_cast<double>(now - last_t) * 1e-9;
    const uint64_t cycles = stats_.cycles.load();
    const double cpu = cpu_seconds();
    s.lifecycle = lifecycle_.load();
    s.stamp_ns = realtime_ns();
    s.uptime_s = static_cast<double>(now - start_mono_ns_) * 1e-9;
    s.cycles = cycles;
    s.rate_hz = dt > 0 ? static_cast<double>(cycles - last_cycles) / dt : 0.0;
    s.lateness_p50_us = stats_.lateness.quantile_us(0.5);
    s.lateness_p99_us = stats_.lateness.quantile_us(0.99);
    s.lateness_max_us = static_cast<double>(stats_.lateness.max_ns()) / 1000.0;
    s.compute_p50_us = stats_.compute.quantile_us(0.5);
    s.compute_max_us = static_cast<double>(stats_.compute.max_ns()) / 1000.0;
    uint64_t misses = 0, gaps = 0;
    for (const auto& r : readers_) {
      misses += r->deadline_misses.load(std::memory_order_relaxed);
      gaps += r->monitor.sequence_gaps();
    }
    s.deadline_misses = misses;
    s.sequence_gaps = gaps;
    s.cpu_percent = dt > 0 ? 100.0 * (cpu - last_cpu) / dt : 0.0;
    {
      std::lock_guard lk(mu_);
      if (detail_provider_) detail_ = detail_provider_();
      set_string(s.detail, detail_);
      set_string(s.inputs, stream_inputs_);
    }
    status_writer_.write(s);
    last_cycles = cycles;
    last_cpu = cpu;
    last_t = now;
    if (last) break;
    next += period_ns;
    std::unique_lock lk(heartbeat_mu_);
    const bool stop = heartbeat_cv_.wait_until(
        lk, std::chrono::steady_clock::time_point(std::chrono::nanoseconds(next)),
        [this] { return heartbeat_stop_; });
    if (stop) {
      lifecycle_.store(exo_kLifecycleFinalized);
      last = true;
    }
  }
}

bool Service::endpoints_matched(std::string& missing) const {
  missing.clear();
  for (const RawReader* r : required_readers_)
    if (r->matched_writers() < 1) missing += (missing.empty() ? "" : ", ") + ("reader " + r->topic());
  for (const RawWriter* w : required_writers_)
    if (w->matched_readers() < 1) missing += (missing.empty() ? "" : ", ") + ("writer " + w->topic());
  return missing.empty();
}

std::vector<std::string> status_inputs(const exo_ServiceStatus& s) {
  std::vector<std::string> out;
  const std::string_view text(s.inputs);
  for (size_t b = 0; b < text.size();) {
    const size_t e = std::min(text.find(',', b), text.size());
    if (e > b) out.emplace_back(text.substr(b, e - b));
    b = e + 1;
  }
  return out;
}

void Service::add_stream_input(const std::string& topic) {
  std::lock_guard lk(mu_);
  // A supervisor of a fleet reads a topic once per device: named once.
  if (("," + stream_inputs_ + ",").find("," + topic + ",") == std::string::npos)
    stream_inputs_ += (stream_inputs_.empty() ? "" : ",") + topic;
}

std::string Service::stream_readers_missing() const {
  std::string missing;
  std::lock_guard lk(mu_);
  for (const RawWriter* w : stream_writers_) {
    int32_t expected = 0;
    std::string readers;
    for (const auto& name : opt_.peers) {
      const auto it = peers_.find(name);
      if (it == peers_.end() || std::string_view(it->second.last.device) != opt_.device) continue;
      const auto inputs = status_inputs(it->second.last);
      if (std::find(inputs.begin(), inputs.end(), w->topic()) != inputs.end()) {
        ++expected;
        readers += (readers.empty() ? "" : ", ") + name;
      }
    }
    const int32_t matched = w->matched_readers();
    if (matched < expected)
      missing += (missing.empty() ? "" : "; ") + fmt::format("writer {}: {} of the {} readers of {} matched", w->topic(),
                                                             matched, expected, readers);
  }
  return missing;
}

bool Service::wait_until_ready() {
  start_heartbeat();
  const int64_t deadline = mono_ns() + static_cast<int64_t>(opt_.startup_timeout_s * 1e9);
  std::string missing;
  while (!endpoints_matched(missing)) {
    if (stop_requested()) return false;
    if (mono_ns() > deadline) {
      log_error("{}: start-up timeout ({} s): not matched: {}", opt_.name, opt_.startup_timeout_s, missing);
      set_lifecycle(exo_kLifecycleError);
      set_detail("start-up timeout, not matched: " + missing);
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  set_lifecycle(exo_kLifecycleActive);
  int64_t unmatched_since = 0;
  std::string unmatched_first;
  for (;;) {
    missing.clear();
    {
      std::lock_guard lk(mu_);
      for (const auto& p : opt_.peers) {
        auto it = peers_.find(p);
        if (it == peers_.end() || it->second.lifecycle != exo_kLifecycleActive)
          missing += (missing.empty() ? "" : ", ") + p;
      }
    }
    // Active peers have matched the writers they read (their side); ours may not have matched
    // them yet (discovery is not symmetric in time), and a sample written now would miss them:
    // in lock-step that sample's answer never comes.
    if (missing.empty()) {
      missing = stream_readers_missing();
      if (!missing.empty() && unmatched_since == 0) {
        unmatched_since = mono_ns();
        unmatched_first = missing;
      }
    }
    if (missing.empty()) {
      if (unmatched_since != 0)
        log_info("{}: waited {:.1f} ms for its writers to match every peer reading them ({})", opt_.name,
                 static_cast<double>(mono_ns() - unmatched_since) * 1e-6, unmatched_first);
      return true;
    }
    if (stop_requested()) return false;
    if (mono_ns() > deadline) {
      log_error("{}: start-up timeout ({} s): peers not active or not matched: {}", opt_.name,
                opt_.startup_timeout_s, missing);
      set_lifecycle(exo_kLifecycleError);
      set_detail("start-up timeout, peers not active: " + missing);
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

bool Service::stop_requested() { return g_stop.load(std::memory_order_relaxed); }
void Service::request_stop() { g_stop.store(true); }

void Service::install_signal_handlers() {
  struct sigaction sa{};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  signal(SIGPIPE, SIG_IGN);
}

std::string Service::apply_realtime() {
  if (opt_.rt_priority <= 0) return "normal scheduling (no --rt-priority)";
  std::string result;
  sched_param sp{};
  sp.sched_priority = opt_.rt_priority;
  if (sched_setscheduler(0, SCHED_FIFO, &sp) == 0)
    result = "SCHED_FIFO priority " + std::to_string(opt_.rt_priority);
  else
    result = std::string("SCHED_FIFO refused (") + std::strerror(errno) + "), normal scheduling";
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) result += ", memory locked";
  else result += std::string(", mlockall refused (") + std::strerror(errno) + ")";
  return result;
}

nlohmann::json Service::reader_stats() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& r : readers_) {
    const CycleMonitor& m = r->monitor;
    j[r->topic] = {{"samples", m.samples()},
                     {"deadline_misses", r->deadline_misses.load()},
                     {"sequence_gaps", m.sequence_gaps()},
                     {"late_arrivals", m.late_arrivals()},
                     {"max_gap_us", static_cast<double>(m.max_gap_ns()) / 1000.0}};
  }
  return j;
}

void Service::write_stats(const nlohmann::json& extra) {
  if (opt_.stats_out.empty()) return;
  nlohmann::json j = extra;
  j["name"] = opt_.name;
  j["kind"] = kind_;
  j["vendor"] = vendor_name(vendor_);
  j["pid"] = getpid();
  j["host"] = opt_.host;
  j["cycles"] = stats_.cycles.load();
  j["lateness_us"] = {{"p50", stats_.lateness.quantile_us(0.5)},
                      {"p99", stats_.lateness.quantile_us(0.99)},
                      {"max", static_cast<double>(stats_.lateness.max_ns()) / 1000.0}};
  j["compute_us"] = {{"p50", stats_.compute.quantile_us(0.5)},
                     {"p99", stats_.compute.quantile_us(0.99)},
                     {"max", static_cast<double>(stats_.compute.max_ns()) / 1000.0}};
  j["readers"] = reader_stats();
  j["cpu_s"] = cpu_seconds();
  j["uptime_s"] = static_cast<double>(mono_ns() - start_mono_ns_) * 1e-9;
  const std::string tmp = opt_.stats_out + ".tmp";
  {
    std::ofstream out(tmp);
    out << j.dump(2) << "\n";
  }
  std::filesystem::rename(tmp, opt_.stats_out);
}

}  // namespace exo::rt
