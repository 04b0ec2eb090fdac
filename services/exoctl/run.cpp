// exoctl run: starts a manifest's services, supervises them, stops them all cleanly, and turns
// their statistics and the safety events into the run report.
#include "run.hpp"

#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <thread>

#include "client.hpp"
#include "exo/runtime/clock.hpp"
#include "exo/runtime/service.hpp"

namespace exo::ctl {
namespace {

namespace fs = std::filesystem;

std::atomic<int> g_signal{0};
void on_signal(int sig) { g_signal.store(sig); }

std::string bin_dir() {
  std::error_code ec;
  return fs::read_symlink("/proc/self/exe", ec).parent_path().string();
}

struct Child {
  const ServiceSpec* spec = nullptr;
  std::vector<std::string> argv;
  pid_t pid = -1;
  int exit_code = 0;  // of the last process; negative = killed by that signal
  bool running = false;
  bool stopped_by_us = false;
  int restarts = 0;
  int64_t restart_at_ns = 0;
  std::vector<int> exits;  // every exit code seen (restarts included)
  std::vector<int> pids;
};

}  // namespace

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ",") + x;
  return s;
}

rt::DiscoveryConfig discovery_config(const Manifest& m, const HostSpec& host, const std::string& vendor) {
  rt::DiscoveryConfig d;
  d.interface_name = host.interface_name;
  d.multicast = m.multicast_discovery;
  // Multicast: the other hosts are found by multicast alone (the local peer stays the default).
  if (!m.multicast_discovery) d.peers = m.peer_addresses();
  if (vendor == "fastdds") d.discovery_server = m.discovery_server_address();
  return d;
}

namespace {

// The device of a manifest (simulator or hardware gateway) is the loop's clock.
bool is_device(const ServiceSpec& s) {
  return s.executable == "exo-sim" || s.executable == "exo-gateway" || s.executable == "exo-replay";
}

// A run whose device runs lock-step: every service is told (--lockstep), since their QoS must agree.
bool lockstep_run(const Manifest& m) {
  return std::any_of(m.services.begin(), m.services.end(), [](const ServiceSpec& s) {
    return is_device(s) && std::any_of(s.params.begin(), s.params.end(), [](const auto& kv) {
             return kv.first == "mode" && kv.second == "lockstep";
           });
  });
}

std::vector<std::string> service_argv(const Manifest& m, const ServiceSpec& s, const HostSpec& host,
                                      const RunOptions& o, const std::string& stats_path,
                                      const std::vector<std::string>& peers) {
  std::vector<std::string> a = {bin_dir() + "/" + s.executable,
                                "--name", s.name,
                                "--dds", s.dds,
                                "--domain", std::to_string(o.domain_override >= 0 ? static_cast<uint32_t>(o.domain_override) : m.domain),
                                "--qos", m.qos_profile,
                                "--host", host.name,
                                "--iface", host.interface_name,
                                "--stats-out", stats_path,
                                "--startup-timeout", std::to_string(o.startup_timeout_s)};
  const rt::DiscoveryConfig d = discovery_config(m, host, s.dds);
  if (d.multicast) {
    a.push_back("--dds-multicast");
  } else {
    a.push_back("--dds-peers");
    a.push_back(join(d.peers));
  }
  if (!d.discovery_server.empty()) {
    a.push_back("--dds-discovery-server");
    a.push_back(d.discovery_server);
  }
  if (!m.device.empty()) {
    a.push_back("--device");
    a.push_back(m.device);
  }
  if (!peers.empty()) {
    a.push_back("--peers");
    a.push_back(join(peers));
  }
  if (lockstep_run(m)) a.push_back("--lockstep");
  for (const auto& [k, v] : s.params) {
    a.push_back("-p");
    a.push_back(k + "=" + v);
  }
  a.insert(a.end(), s.extra_args.begin(), s.extra_args.end());
  return a;
}

pid_t spawn(const std::vector<std::string>& argv) {
  std::vector<char*> args;
  for (const auto& s : argv) args.push_back(const_cast<char*>(s.c_str()));
  args.push_back(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    // The services get exoctl's signals only through exoctl: Ctrl-C in a terminal reaches the
    // whole foreground group, and a clean stop needs one order.
    setpgid(0, 0);
    // If exoctl itself dies (kill -9), its services stop instead of running on unsupervised.
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
    execv(args[0], args.data());
    std::fprintf(stderr, "exoctl: cannot execute %s: %s\n", args[0], std::strerror(errno));
    _exit(127);
  }
  return pid;
}

int decode_status(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return -WTERMSIG(status);
  return -1;
}

// The Fast DDS discovery server of a `discovery: server` manifest, on its host: started before
// the services, stopped after them. `fastdds discovery` is a Python wrapper that runs this
// executable as its child; running it directly lets PR_SET_PDEATHSIG stop it if exoctl dies.
struct DiscoveryServerProcess {
  std::string address;  // address:port
  std::vector<std::string> argv;
  int restarts = 0;
  int64_t restart_at_ns = 0;
  pid_t pid = -1;
  int exit_code = 0;
  bool exited = false;

  bool poll() {
    int status = 0;
    if (pid > 0 && !exited && waitpid(pid, &status, WNOHANG) == pid) {
      exited = true;
      exit_code = decode_status(status);
    }
    return exited;
  }
  void stop() {
    if (pid <= 0 || poll()) return;
    kill(pid, SIGINT);
    const int64_t kill_at = rt::mono_ns() + 3'000'000'000LL;
    while (!poll()) {
      if (rt::mono_ns() > kill_at) kill(pid, SIGKILL);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
};

std::string find_on_path(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::string dirs = path ? path : "/usr/bin:/bin";
  size_t start = 0;
  while (start <= dirs.size()) {
    const size_t end = std::min(dirs.find(':', start), dirs.size());
    const fs::path p = fs::path(dirs.substr(start, end - start)) / name;
    if (access(p.c_str(), X_OK) == 0) return p.string();
    start = end + 1;
  }
  return "";
}

nlohmann::json read_json(const std::string& path) {
  std::ifstream in(path);
  if (!in) return nullptr;
  try {
    return nlohmann::json::parse(in);
  } catch (const std::exception&) {
    return nullptr;
  }
}

std::string fmt_us(double us) {
  char b[32];
  if (us >= 1000.0) std::snprintf(b, sizeof b, "%.2f ms", us / 1000.0);
  else std::snprintf(b, sizeof b, "%.0f us", us);
  return b;
}

}  // namespace

int check_services(const Manifest& m, const std::vector<const ServiceSpec*>& services, const RunOptions& o) {
  // Every service validates its own parameters first, so nothing starts if any is wrong. All at
  // once (each prefixes its messages with its name): a run's start-up is a tenth of a short
  // lock-step run.
  std::vector<pid_t> pids;
  for (const ServiceSpec* s : services) {
    const HostSpec& host = *std::find_if(m.hosts.begin(), m.hosts.end(), [&](const HostSpec& h) { return h.name == s->host; });
    auto argv = service_argv(m, *s, host, o, "/dev/null", {});
    argv.push_back("--check-config");
    pids.push_back(spawn(argv));
  }
  int failures = 0;
  for (size_t i = 0; i < services.size(); ++i) {
    const ServiceSpec* s = services[i];
    int status = 0;
    waitpid(pids[i], &status, 0);
    const int code = decode_status(status);
    if (code != 0) {
      if (s->line > 0)
        std::cerr << m.path << ":" << s->line << ": service " << s->name << ": configuration refused (exit " << code << ")\n";
      else
        std::cerr << "exoctl: " << s->name << ": configuration refused (exit " << code << ")\n";
      ++failures;
    }
  }
  return failures;
}

int run_manifest(const Manifest& m, const RunOptions& o) {
  std::vector<const ServiceSpec*> selected;
  for (const auto& s : m.services)
    if (o.host.empty() || s.host == o.host) selected.push_back(&s);
  if (selected.empty()) {
    std::cerr << "exoctl: no service of " << m.path << " runs on host '" << o.host << "'\n";
    return 2;
  }
  // The recorder is exoctl's own observer, not a service of the manifest: it starts first and
  // stops last, so that it holds every sample of the run it received.
  ServiceSpec recorder_spec;
  if (!o.record_path.empty()) {
    recorder_spec.name = "recorder";
    recorder_spec.executable = "recorder";
    recorder_spec.host = selected.front()->host;
    recorder_spec.extra_args = {"--out", o.record_path, "--manifest", m.path};
    if (o.overwrite_recording) recorder_spec.extra_args.push_back("--overwrite");
    if (!o.record_topics.empty()) {
      recorder_spec.extra_args.push_back("--topics");
      recorder_spec.extra_args.insert(recorder_spec.extra_args.end(), o.record_topics.begin(), o.record_topics.end());
    }
    selected.insert(selected.begin(), &recorder_spec);
  }
  // Every service (and the recorder: an existing or unwritable file) checks its configuration
  // first, so that nothing starts if any is wrong.
  if (check_services(m, selected, o) != 0) {
    std::cerr << "exoctl: nothing started\n";
    return 2;
  }
  const uint32_t domain = o.domain_override >= 0 ? static_cast<uint32_t>(o.domain_override) : m.domain;
  std::string work = o.work_dir;
  if (work.empty()) {
    char tmpl[] = "/tmp/exoctl-run-XXXXXX";
    work = mkdtemp(tmpl);
  }
  fs::create_directories(work);

  // exoctl's own participant discovers as its host's services do.
  ClientOptions co;
  co.domain = domain;
  co.qos_path = m.qos_profile;
  // With a discovery server every service is a Fast DDS client of it, and so is exoctl.
  if (m.discovery_server) co.vendor = "fastdds";
  co.device = m.device;
  if (const HostSpec* h = m.host(selected.front()->host)) co.discovery = discovery_config(m, *h, co.vendor);
  Client client(co);

  struct sigaction sa{};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  std::vector<std::string> all_names;
  for (const ServiceSpec* s : selected) all_names.push_back(s->name);
  for (const auto& s : m.services)
    if (std::find(all_names.begin(), all_names.end(), s.name) == all_names.end()) all_names.push_back(s.name);
  std::vector<Child> children;
  for (const ServiceSpec* s : selected) {
    Child c;
    c.spec = s;
    const HostSpec& host = *std::find_if(m.hosts.begin(), m.hosts.end(), [&](const HostSpec& h) { return h.name == s->host; });
    // The clock of the loop waits for every other service; the others only for their matches.
    std::vector<std::string> peers;
    if (is_device(*s))
      for (const auto& n : all_names) if (n != s->name) peers.push_back(n);
    c.argv = service_argv(m, *s, host, o, work + "/" + s->name + ".json", peers);
    children.push_back(std::move(c));
  }
  DiscoveryServerProcess server;
  if (m.discovery_server && (o.host.empty() || o.host == m.discovery_server->host)) {
    server.address = m.discovery_server_address();
    const std::string exe = find_on_path("fast-discovery-server");
    if (exe.empty()) {
      std::cerr << "exoctl: the manifest asks for a Fast DDS discovery server on " << m.discovery_server->host
                << ", but fast-discovery-server is not on PATH (Debian package fastdds-tools); nothing started\n";
      return 2;
    }
    const rt::ServerAddress a = rt::parse_server_address(server.address);
    server.argv = {exe, "-i", "0", "-l", a.address, "-p", std::to_string(a.port)};
    server.pid = spawn(server.argv);
    // A server that cannot bind (port taken, address not on this host) exits at once.
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    if (server.poll()) {
      std::cerr << "exoctl: the Fast DDS discovery server on " << server.address << " exited with code " << server.exit_code
                << " (is the port in use, or the address not this host's?); nothing started\n";
      return 2;
    }
    std::cout << "exoctl: started the Fast DDS discovery server on " << server.address << " (pid " << server.pid << ")\n";
  }
  const int64_t launch_ns = rt::mono_ns();
  const int64_t launch_rt_ns = rt::realtime_ns();
  std::cout << "exoctl: starting " << m.name << (m.device.empty() ? "" : " as device " + m.device) << " ("
            << children.size() << " services, DDS domain " << domain
            << ", work directory " << work << ")\n" << std::flush;
  for (auto& c : children) {
    c.pid = spawn(c.argv);
    c.pids.push_back(c.pid);
    c.running = true;
    std::cout << "exoctl: started " << c.spec->name << " (" << c.spec->dds << ", pid " << c.pid << ")\n";
  }
  std::cout << std::flush;

  // The duration counts from the moment every service is active (the loop is running).
  int64_t active_ns = 0;
  int64_t stop_at_ns = INT64_MAX;
  bool stopping = false;
  int64_t stop_requested_ns = 0;
  std::string stop_reason;
  bool device_finished = false;
  int64_t last_progress = 0;
  for (;;) {
    const int64_t now = rt::mono_ns();
    // The discovery server holds no state the clients cannot send again: restarted, at most
    // once a second (one that cannot bind would exit at once again).
    if (server.pid > 0 && !stopping && server.poll() && now >= server.restart_at_ns) {
      std::cout << "exoctl: the Fast DDS discovery server (pid " << server.pid << ") exited with code " << server.exit_code
                << ", restarting it\n" << std::flush;
      server.pid = spawn(server.argv);
      server.exited = false;
      server.restart_at_ns = now + 1'000'000'000LL;
      ++server.restarts;
    }
    for (auto& c : children) {
      if (!c.running) {
        if (!stopping && c.restart_at_ns != 0 && now >= c.restart_at_ns) {
          c.restart_at_ns = 0;
          c.pid = spawn(c.argv);
          c.pids.push_back(c.pid);
          c.running = true;
          ++c.restarts;
          std::cout << "exoctl: restarted " << c.spec->name << " (pid " << c.pid << ")\n" << std::flush;
        }
        continue;
      }
      int status = 0;
      if (waitpid(c.pid, &status, WNOHANG) == c.pid) {
        c.running = false;
        c.exit_code = decode_status(status);
        c.exits.push_back(c.exit_code);
        if (!stopping) {
          std::cout << "exoctl: " << c.spec->name << " (pid " << c.pid << ") exited with "
                    << (c.exit_code < 0 ? "signal " + std::to_string(-c.exit_code) : "code " + std::to_string(c.exit_code))
                    << (c.spec->restart_on_failure ? ", restarting in " + std::to_string(c.spec->restart_delay_s) + " s" : "")
                    << "\n" << std::flush;
          if (c.spec->restart_on_failure)
            c.restart_at_ns = now + static_cast<int64_t>(c.spec->restart_delay_s * 1e9);
        }
      }
    }
    if (!active_ns) {
      // Every service of the manifest, on every host: the device's loop starts only then, so a
      // host's share counts its duration from there too (not from its own services alone).
      const auto st = client.statuses();
      auto active = [&](const std::string& name) {
        auto it = st.find(name);
        return it != st.end() && it->second.lifecycle == exo_kLifecycleActive;
      };
      const bool all = std::all_of(all_names.begin(), all_names.end(), active) &&
                       std::all_of(children.begin(), children.end(), [&](const Child& c) { return active(c.spec->name); });
      if (all) {
        active_ns = now;
        if (o.duration_s > 0) stop_at_ns = now + static_cast<int64_t>(o.duration_s * 1e9);
        std::cout << "exoctl: all services active after " << std::fixed << std::setprecision(2)
                  << static_cast<double>(now - launch_ns) * 1e-9 << " s; running"
                  << (o.duration_s > 0 ? " for " + std::to_string(o.duration_s) + " s" : " until Ctrl-C") << "\n" << std::flush;
      } else if (now - launch_ns > static_cast<int64_t>((o.startup_timeout_s + 2.0) * 1e9) && !stopping) {
        std::string missing;
        for (const auto& c : children) {
          auto it = st.find(c.spec->name);
          if (it == st.end() || it->second.lifecycle != exo_kLifecycleActive)
            missing += (missing.empty() ? "" : ", ") + c.spec->name +
                       (it == st.end() ? " (never seen)" : std::string(" (") + lifecycle_name(it->second.lifecycle) + ": " + it->second.detail + ")");
        }
        stop_reason = "start-up timeout: not active: " + missing;
        std::cerr << "exoctl: " << stop_reason << "\n";
        stopping = true;
        stop_requested_ns = now;
      }
    }
    if (!stopping && (g_signal.load() != 0 || now >= stop_at_ns)) {
      stop_reason = g_signal.load() ? std::string("signal ") + strsignal(g_signal.load()) : "duration elapsed";
      stopping = true;
      stop_requested_ns = now;
    }
    // The loop's clock ended by itself (a replay at the end of its recording, a device run with
    // its own duration_s): the run is over.
    if (!stopping && active_ns) {
      const auto dev = std::find_if(children.begin(), children.end(), [](const Child& c) { return is_device(*c.spec); });
      if (dev != children.end() && !dev->running && dev->exit_code == 0) {
        stop_reason = dev->spec->name + " finished";
        device_finished = true;
        stopping = true;
        stop_requested_ns = now;
      }
    }
    if (!stopping && std::none_of(children.begin(), children.end(), [](const Child& c) { return c.running || c.restart_at_ns; })) {
      stop_reason = "every service exited";
      stopping = true;
      stop_requested_ns = now;
    }
    if (stopping) {
      // A loop that never ran: name the services of other hosts that never appeared on the
      // domain, by host (a machine that is off, unplugged, or has not started its share).
      if (!active_ns) {
        const auto st = client.statuses();
        std::map<std::string, std::string> unseen;
        for (const auto& sv : m.services)
          if (!st.count(sv.name) && std::none_of(children.begin(), children.end(), [&](const Child& c) { return c.spec->name == sv.name; }))
            unseen[sv.host] += (unseen[sv.host].empty() ? "" : ", ") + sv.name;
        for (const auto& [h, names] : unseen) stop_reason += "; host " + h + " never appeared (" + names + " not seen)";
        if (!unseen.empty()) std::cerr << "exoctl: " << stop_reason << "\n";
      }
      break;
    }
    if (o.progress && active_ns && now - last_progress > 2'000'000'000) {
      last_progress = now;
      const auto st = client.statuses();
      exo_SafetyState ss{};
      const bool have = client.safety_state(ss);
      auto sim = std::find_if(children.begin(), children.end(), [](const Child& c) { return is_device(*c.spec); });
      std::cout << "exoctl: t=" << std::fixed << std::setprecision(1) << static_cast<double>(now - active_ns) * 1e-9 << " s";
      if (sim != children.end() && st.count(sim->spec->name))
        std::cout << "  cycles " << st.at(sim->spec->name).cycles << " (" << std::setprecision(0) << st.at(sim->spec->name).rate_hz << " Hz)";
      std::cout << "  safety " << (have ? level_name(ss.level) : "unknown");
      if (sim != children.end() && st.count(sim->spec->name) && st.at(sim->spec->name).detail[0])
        std::cout << "  " << st.at(sim->spec->name).detail;
      std::cout << "\n" << std::flush;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }

  // Stop: every service at once (each finishes its cycle and writes its statistics), then the
  // recorder, once nothing is left to record.
  auto is_recorder = [&](const Child& c) { return c.spec == &recorder_spec; };
  for (const bool recorders : {false, true}) {
  for (auto& c : children)
    if (c.running && is_recorder(c) == recorders) {
      c.stopped_by_us = true;
      kill(c.pid, SIGTERM);
    }
  const int64_t kill_at = rt::mono_ns() + 5'000'000'000LL;
  while (std::any_of(children.begin(), children.end(), [&](const Child& c) { return c.running && is_recorder(c) == recorders; })) {
    for (auto& c : children) {
      if (!c.running || is_recorder(c) != recorders) continue;
      int status = 0;
      if (waitpid(c.pid, &status, WNOHANG) == c.pid) {
        c.running = false;
        c.exit_code = decode_status(status);
        c.exits.push_back(c.exit_code);
      } else if (rt::mono_ns() > kill_at) {
        std::cerr << "exoctl: " << c.spec->name << " did not stop within 5 s: killed\n";
        kill(c.pid, SIGKILL);
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  }
  // The Fast DDS services' discovery goes through the server: it stops last.
  server.stop();

  // The report.
  nlohmann::json report;
  report["manifest"] = m.path;
  report["name"] = m.name;
  report["domain"] = domain;
  report["device"] = m.device;
  report["stop_reason"] = stop_reason;
  report["startup_s"] = active_ns ? static_cast<double>(active_ns - launch_ns) * 1e-9 : -1.0;
  nlohmann::json services = nlohmann::json::array();
  nlohmann::json deadline = nlohmann::json::object(), gaps = nlohmann::json::object();
  nlohmann::json per_service = nlohmann::json::object();
  double cpu_s = 0, wall_s = 0;
  nlohmann::json device;
  for (const auto& c : children) {
    const nlohmann::json stats = read_json(work + "/" + c.spec->name + ".json");
    services.push_back({{"name", c.spec->name},
                        {"executable", c.spec->executable},
                        {"vendor", c.spec->dds},
                        {"host", c.spec->host},
                        {"pid", c.pid},
                        {"pids", c.pids},
                        {"exit_code", c.exit_code},
                        {"exit_codes", c.exits},
                        {"restarts", c.restarts}});
    if (stats.is_null()) continue;
    per_service[c.spec->name] = stats;
    // The recorder's readers observe the same streams: counting them would count misses twice.
    if (stats.contains("readers") && !is_recorder(c))
      for (const auto& [topic, r] : stats["readers"].items()) {
        deadline[topic] = deadline.value(topic, 0) + r.value("deadline_misses", 0);
        gaps[topic] = gaps.value(topic, 0) + r.value("sequence_gaps", 0);
      }
    cpu_s += stats.value("cpu_s", 0.0);
    wall_s = std::max(wall_s, stats.value("uptime_s", 0.0));
    if (stats.contains("device")) device = stats["device"];
    if (is_recorder(c)) report["recording"] = {{"file", o.record_path}, {"statistics", stats}};
  }
  report["services"] = services;
  report["deadline_misses"] = deadline;
  report["sequence_gaps"] = gaps;
  if (!device.is_null()) {
    report["duration_s"] = device["duration_s"];
    report["cycles"] = device["cycles"];
    report["commands_applied"] = device["commands_applied"];
    const double cycles = device["cycles"].get<double>();
    report["commands_applied_pct"] = cycles > 0 ? 100.0 * device["commands_applied"].get<double>() / cycles : 0.0;
    report["e2e_latency_us"] = device["e2e_latency_us"];
    report["tracking_rmse_deg"] = device["tracking_rmse_deg"];
    report["watchdog"] = device["watchdog"];
    report["loop_mode"] = device["mode"];
    const auto dev = std::find_if(children.begin(), children.end(), [](const Child& c) { return is_device(*c.spec); });
    const nlohmann::json sim = dev != children.end() ? per_service.value(dev->spec->name, nlohmann::json::object())
                                                     : nlohmann::json::object();
    report["loop_lateness_us"] = sim.value("lateness_us", nlohmann::json::object());
    report["loop_compute_us"] = sim.value("compute_us", nlohmann::json::object());
    if (sim.contains("human_torque_rms_nm")) report["human_torque_rms_nm"] = sim["human_torque_rms_nm"];
  } else {
    report["duration_s"] = 0;
    report["cycles"] = 0;
    report["commands_applied"] = 0;
  }
  report["cpu_percent_of_one_core"] = wall_s > 0 ? 100.0 * cpu_s / wall_s : 0.0;
  // Event times count from the start of the loop (as the device's watchdog transitions do).
  const int64_t t0_rt_ns = device.is_null() ? launch_rt_ns : device.value("loop_start_realtime_ns", launch_rt_ns);
  int64_t stop_rt_ns = launch_rt_ns + (stop_requested_ns - launch_ns);
  // A device that finished by itself ended the loop before exoctl saw it: what the streams'
  // end causes from then on belongs to the stop as well.
  if (device_finished && !device.is_null())
    stop_rt_ns = std::min(stop_rt_ns, t0_rt_ns + static_cast<int64_t>(device.value("duration_s", 0.0) * 1e9));
  nlohmann::json events = nlohmann::json::array(), shutdown_events = nlohmann::json::array();
  for (const auto& e : client.events()) {
    nlohmann::json j = {{"time_s", static_cast<double>(e.event.stamp_ns - t0_rt_ns) * 1e-9},
                        {"level", level_name(e.event.to_level)},
                        {"from", level_name(e.event.from_level)},
                        {"cause", e.event.cause},
                        {"source", e.event.source},
                        {"detail", e.event.detail}};
    // Events after the stop was requested come from the stop itself (streams ending).
    (e.event.stamp_ns <= stop_rt_ns ? events : shutdown_events).push_back(j);
  }
  report["safety_events"] = events;
  report["shutdown_safety_events"] = shutdown_events;
  report["per_service"] = per_service;
  if (server.pid > 0)
    report["discovery_server"] = {{"address", server.address}, {"pid", server.pid}, {"exit_code", server.exit_code},
                                  {"restarts", server.restarts}};

  if (!o.report_path.empty()) {
    std::ofstream out(o.report_path);
    out << report.dump(2) << "\n";
  }
  print_summary(report, std::cout);
  const bool clean = std::all_of(children.begin(), children.end(), [](const Child& c) {
    return c.exit_code == 0 || c.exit_code == -SIGTERM;
  });
  return active_ns && clean ? 0 : 1;
}

void print_summary(const nlohmann::json& r, std::ostream& out) {
  out << "\n=== run " << r.value("name", "?") << ": " << r.value("stop_reason", "") << " ===\n";
  out << std::fixed << std::setprecision(2);
  const double cycles = r.value("cycles", 0.0);
  if (!r.contains("loop_mode")) {
    // No device ran here: another host's share has it, or it never started its loop.
    out << "loop:        did not run on this host\n";
  } else {
    out << "loop:        " << r.value("duration_s", 0.0) << " s, " << static_cast<uint64_t>(cycles) << " cycles ("
        << r.value("loop_mode", "?") << ")\n";
    out << "commands:    " << r.value("commands_applied", 0) << " applied in time ("
        << r.value("commands_applied_pct", 0.0) << " % of cycles)\n";
  }
  if (r.contains("e2e_latency_us")) {
    const auto& l = r["e2e_latency_us"];
    out << "latency:     sensor sample -> command at the device: p50 " << fmt_us(l.value("p50", 0.0)) << ", p99 "
        << fmt_us(l.value("p99", 0.0)) << ", max " << fmt_us(l.value("max", 0.0)) << "\n";
  }
  if (r.contains("loop_lateness_us")) {
    const auto& l = r["loop_lateness_us"];
    out << "loop timing: wake-up lateness p50 " << fmt_us(l.value("p50", 0.0)) << ", p99 " << fmt_us(l.value("p99", 0.0))
        << ", max " << fmt_us(l.value("max", 0.0)) << "\n";
  }
  out << "tracking:    RMSE reference vs knee angle " << r.value("tracking_rmse_deg", 0.0) << " deg\n";
  out << "CPU:         " << r.value("cpu_percent_of_one_core", 0.0) << " % of one core, all services\n";
  if (r.contains("discovery_server"))
    out << "discovery:   Fast DDS discovery server on " << r["discovery_server"].value("address", "") << ", restarted "
        << r["discovery_server"].value("restarts", 0) << " time(s)\n";
  out << "deadlines:   ";
  bool any = false;
  const nlohmann::json misses = r.value("deadline_misses", nlohmann::json::object());
  for (const auto& [t, n] : misses.items()) {
    if (n.get<uint64_t>() == 0) continue;
    out << (any ? ", " : "") << t << " " << n.get<uint64_t>() << " missed";
    any = true;
  }
  out << (any ? "" : "no deadline missed") << " (all readers"
      << (r.value("loop_mode", "") == "lockstep" ? "; lock-step: the 1 kHz streams carry none" : "") << ")\n";
  const nlohmann::json ev = r.value("safety_events", nlohmann::json::array());
  out << "safety:      " << ev.size() << " event(s)\n";
  for (const auto& e : ev)
    out << "  " << std::setw(7) << e.value("time_s", 0.0) << " s  " << std::setw(15) << std::left << e.value("level", "")
        << std::right << " " << e.value("cause", "") << " [" << e.value("source", "") << "] " << e.value("detail", "") << "\n";
  if (r.contains("watchdog")) {
    out << "watchdog:    device-side transitions:";
    const auto& t = r["watchdog"]["transitions"];
    if (t.empty()) out << " none";
    out << "\n";
    for (const auto& e : t)
      out << "  " << std::setw(7) << e.value("time_s", 0.0) << " s  torque " << (e.value("motor_on", false) ? "on " : "off")
          << "  " << e.value("trips", "") << "\n";
  }
  if (r.contains("recording")) {
    const auto& st = r["recording"].value("statistics", nlohmann::json::object());
    out << "recording:   " << r["recording"].value("file", "") << ", " << st.value("rows_total", 0) << " rows, "
        << st.value("ring_overflows_total", 0) << " ring overflows\n";
  }
  out << "services:\n";
  const nlohmann::json services = r.value("services", nlohmann::json::array());
  for (const auto& s : services)
    out << "  " << std::setw(20) << std::left << s.value("name", "") << std::right << " " << std::setw(8)
        << s.value("vendor", "") << "  pid " << std::setw(7) << s.value("pid", 0) << "  exit " << s.value("exit_code", 0)
        << (s.value("restarts", 0) ? "  restarts " + std::to_string(s.value("restarts", 0)) : "") << "\n";
  out << std::flush;
}

}  // namespace exo::ctl
