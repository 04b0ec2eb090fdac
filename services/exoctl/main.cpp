// exoctl: the stack's command-line tool. `run` starts a manifest; `status`, `monitor`, `estop`,
// `reset` and `mode` work over DDS from any host on the domain.
#include <CLI/CLI.hpp>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <set>
#include <thread>

#include "client.hpp"
#include "experiment.hpp"
#include "exo/runtime/clock.hpp"
#include "exo/runtime/dds.hpp"
#include "exo/runtime/service.hpp"
#include "manifest.hpp"
#include "run.hpp"
#include "systemd.hpp"

namespace {

using exo::ctl::Client;
using exo::ctl::ClientOptions;

uint32_t default_domain() {
  const char* d = std::getenv("EXO_DOMAIN");
  return d ? static_cast<uint32_t>(std::strtoul(d, nullptr, 10)) : 0;
}

void add_client_options(CLI::App* cmd, ClientOptions& o) {
  cmd->add_option("--domain", o.domain, "DDS domain id (default $EXO_DOMAIN or 0)")->check(CLI::Range(0, 230));
  cmd->add_option("--dds", o.vendor, "vendor of exoctl's own participant")->check(CLI::IsMember({"cyclone", "fastdds"}));
  cmd->add_option("--qos", o.qos_path, "QoS profile (default deploy/qos.yaml)");
  cmd->add_option("--iface", o.discovery.interface_name, "network interface for DDS");
  cmd->add_option("--dds-peers", o.discovery.peers, "unicast discovery peers")->delimiter(',');
  cmd->add_flag("--dds-multicast", o.discovery.multicast, "discover by multicast too");
  cmd->add_option("--dds-discovery-server", o.discovery.discovery_server,
                  "ADDRESS:PORT of a Fast DDS discovery server (with --dds fastdds)");
  cmd->add_option("--device", o.device, "the device (fleet member) to see or command (default: a lone device)")
      ->check(exo::rt::device_id_problem);
}

void wait_discovery(double seconds) {
  std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<int>(seconds * 1000)));
}

void print_status_table(const std::map<std::string, exo_ServiceStatus>& st, std::ostream& out) {
  const int64_t now = exo::rt::realtime_ns();
  int width = 20;  // "device/name" of a fleet is longer
  for (const auto& kv : st) width = std::max(width, static_cast<int>(kv.first.size()) + 2);
  out << std::left << std::setw(width) << "SERVICE" << std::setw(12) << "HOST" << std::setw(9) << "VENDOR" << std::setw(8)
      << "PID" << std::setw(11) << "STATE" << std::right << std::setw(10) << "CYCLES" << std::setw(9) << "RATE"
      << std::setw(10) << "LATE p99" << std::setw(10) << "COMP p50" << std::setw(8) << "MISSES" << std::setw(7) << "GAPS"
      << std::setw(7) << "CPU%" << std::setw(8) << "AGE" << "\n";
  for (const auto& [name, s] : st) {
    const double age_s = static_cast<double>(now - s.stamp_ns) * 1e-9;
    out << std::left << std::setw(width) << name << std::setw(12) << s.host << std::setw(9) << s.vendor << std::setw(8) << s.pid
        << std::setw(11) << exo::ctl::lifecycle_name(s.lifecycle) << std::right << std::setw(10) << s.cycles << std::fixed
        << std::setprecision(0) << std::setw(8) << s.rate_hz << "/s";
    // Data-driven services have no timed loop, hence no wake-up lateness.
    if (s.lateness_p99_us > 0) out << std::setw(7) << s.lateness_p99_us << " us";
    else out << std::setw(10) << "-";
    out
        << std::setw(7) << s.compute_p50_us << " us" << std::setw(8) << s.deadline_misses << std::setw(7) << s.sequence_gaps
        << std::setprecision(1) << std::setw(7) << s.cpu_percent << std::setw(7) << age_s << "s"
        << (s.lifecycle == exo_kLifecycleActive && age_s > 2.0 ? "  (stale: lost?)" : "") << "\n";
    if (s.detail[0]) out << "    " << s.detail << "\n";
  }
  if (st.empty()) out << "(no service seen on this domain)\n";
}

// Services of named devices (a fleet) among those seen.
bool is_fleet(const std::map<std::string, exo_ServiceStatus>& st) {
  return std::any_of(st.begin(), st.end(), [](const auto& kv) { return kv.second.device[0] != 0; });
}

// A device's id as the fleet views print it.
std::string device_label(const std::string& device) { return device.empty() ? "(lone)" : device; }

std::string safety_text(const exo_SafetyState& ss) {
  return std::string(exo::ctl::level_name(ss.level)) + (ss.latched ? " (latched)" : "") +
         (ss.cause[0] ? std::string(": ") + ss.cause + " [" + ss.source + "]" : "");
}

// "safety: LEVEL ..." for one device; for a fleet, a line per device seen (by its services or
// its supervisor's state), a lone device's as "(lone)".
void print_safety(const exo::ctl::Client& client, const std::map<std::string, exo_ServiceStatus>& st, bool fleet,
                  std::ostream& out) {
  if (!fleet) {
    exo_SafetyState ss{};
    out << "safety: " << (client.safety_state(ss) ? safety_text(ss) : "no supervisor seen") << "\n";
    return;
  }
  const auto states = client.safety_states();
  std::set<std::string> devices;
  for (const auto& kv : st) devices.insert(kv.second.device);
  for (const auto& kv : states) devices.insert(kv.first);
  size_t width = 8;
  for (const auto& d : devices) width = std::max(width, d.size() + 2);
  out << "safety per device:\n";
  for (const auto& d : devices) {
    const auto it = states.find(d);
    out << "  " << std::left << std::setw(static_cast<int>(width)) << device_label(d)
        << (it == states.end() ? "no supervisor seen" : safety_text(it->second)) << "\n";
  }
}

std::string operator_name_default() {
  const char* u = std::getenv("USER");
  return u ? u : "operator";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"exoctl: run and operate the knee exoskeleton stack"};
  app.require_subcommand(1);

  exo::ctl::RunOptions run_opt;
  std::string manifest_path;
  auto* run = app.add_subcommand("run", "start the services of a manifest, supervise them, report");
  run->add_option("manifest", manifest_path, "deployment manifest (deploy/*.yaml)")->required();
  run->add_option("--duration", run_opt.duration_s, "seconds to run once every service is active (default: until Ctrl-C)")
      ->check(CLI::NonNegativeNumber);
  run->add_option("--report", run_opt.report_path, "write the run report (JSON) here");
  run->add_option("--host", run_opt.host, "start only this host's services");
  run->add_option("--domain", run_opt.domain_override, "DDS domain id (overrides the manifest)")->check(CLI::Range(0, 230));
  std::string device_override;
  run->add_option("--device", device_override, "the device id of this stack in a fleet (overrides the manifest)")
      ->check(exo::rt::device_id_problem);
  run->add_option("--work-dir", run_opt.work_dir, "directory for the services' statistics files");
  run->add_option("--startup-timeout", run_opt.startup_timeout_s, "seconds for every service to become active")
      ->check(CLI::PositiveNumber);
  bool quiet = false;
  run->add_flag("--quiet", quiet, "no progress lines");
  std::vector<std::string> overrides;
  run->add_option("--set", overrides, "override a service parameter: SERVICE.KEY=VALUE (repeatable)");
  run->add_option("--record", run_opt.record_path, "record every topic of the run to this HDF5 file");
  run->add_flag("--overwrite", run_opt.overwrite_recording, "replace the --record file if it exists");


  auto* config = app.add_subcommand("config", "print the DDS vendor configuration each service of a host gets, start nothing");
  std::string config_path, config_host;
  config->add_option("manifest", config_path)->required();
  config->add_option("--host", config_host, "only this host's services (default: every host)");

  auto* systemd = app.add_subcommand("systemd", "write the systemd unit that runs a host's share of a manifest at boot");
  std::string systemd_path, systemd_host, systemd_out = ".";
  systemd->add_option("manifest", systemd_path)->required();
  systemd->add_option("--host", systemd_host, "the host (machine) the unit is for")->required();
  systemd->add_option("--out", systemd_out, "directory to write exo-NAME-HOST.service to (default .; - prints it)");

  auto* check = app.add_subcommand("check", "validate a manifest and every service's configuration, start nothing");
  std::string check_path;
  check->add_option("manifest", check_path)->required();
  check->add_option("--set", overrides, "override a service parameter: SERVICE.KEY=VALUE (repeatable)");

  ClientOptions co;
  co.domain = default_domain();
  std::string record_out, record_topics;
  double record_s = 0;
  auto* record = app.add_subcommand("record", "record whatever is on the domain to an HDF5 file");
  add_client_options(record, co);
  record->add_option("--out", record_out, "HDF5 file to write")->required();
  record->add_option("--topics", record_topics, "comma-separated topics (default: every topic of the QoS profile)");
  record->add_option("--duration", record_s, "seconds to record (default: until Ctrl-C)")->check(CLI::NonNegativeNumber);
  double wait_s = 1.5;
  auto* status = app.add_subcommand("status", "list the services alive on the domain, from their heartbeats");
  add_client_options(status, co);
  status->add_option("--wait", wait_s, "seconds to listen before printing")->check(CLI::PositiveNumber);
  bool status_json = false;
  status->add_flag("--json", status_json, "print JSON");

  std::string op_name = operator_name_default(), reason;
  auto* estop = app.add_subcommand("estop", "latch an e-stop in the safety supervisor");
  add_client_options(estop, co);
  estop->add_option("--operator", op_name, "who asks");
  estop->add_option("--reason", reason, "why");

  auto* reset = app.add_subcommand("reset", "ask the supervisor to clear a latched e-stop");
  add_client_options(reset, co);
  reset->add_option("--operator", op_name, "who asks")->required();
  reset->add_option("--reason", reason, "why it is safe now")->required();

  std::string mode_service, mode_name;
  auto* mode = app.add_subcommand(
      "mode", "change a controller's mode (off, transparent, and admittance or the assist controller it runs)");
  add_client_options(mode, co);
  mode->add_option("service", mode_service)->required();
  mode->add_option("mode", mode_name)->required();
  mode->add_option("--operator", op_name, "who asks");

  std::string param_service, param_name;
  double param_value = 0;
  auto* set = app.add_subcommand("set", "change a controller parameter at run time (e.g. assist_ratio, kp, mass)");
  add_client_options(set, co);
  set->add_option("service", param_service)->required();
  set->add_option("name", param_name)->required();
  set->add_option("value", param_value)->required();
  set->add_option("--operator", op_name, "who asks");
  set->add_option("--reason", reason, "why");

  double monitor_s = 0;
  bool once = false;
  auto* monitor = app.add_subcommand("monitor", "live view: rates, latencies, deadline misses, safety state");
  add_client_options(monitor, co);
  monitor->add_option("--duration", monitor_s, "stop after this many seconds (default: until Ctrl-C)");
  monitor->add_flag("--once", once, "print one frame and exit");

  exo::ctl::ExperimentOptions exp;
  auto* experiment = app.add_subcommand("experiment", "run a paper's protocol in lock-step through the real processes and report");
  std::string experiment_list;
  for (const auto& n : exo::ctl::experiment_names()) experiment_list += (experiment_list.empty() ? "" : ", ") + n;
  experiment->add_option("name", exp.name, "experiment: " + experiment_list)->required();
  auto* subject_opt = experiment->add_option("--subject", exp.subject, "simulated subject: s1, s2, s3 (Zhu et al.'s three)");
  experiment->add_option("--subject-file", exp.subject_file,
                         "admittance, voluntary, tele-impedance: estimate with this subject file (from experiment "
                         "calibration: the subject's calibrated musculoskeletal model) in place of the manifest's EMG model")
      ->check(CLI::ExistingFile);
  experiment->add_option("--speed", exp.speeds_kmh, "admittance: walking speed in km/h (repeatable; default 1 and 2)");
  auto* trials_opt = experiment->add_option("--trials", exp.trials,
                                            "admittance: trials per controller and speed (default 5); tele-impedance: "
                                            "stand-ups (default 3)")
                         ->check(CLI::Range(1, 100));
  auto* trial_s_opt = experiment->add_option("--trial-s", exp.trial_s,
                                             "simulated seconds per trial (admittance, default 180) or condition (voluntary, 60)")
      ->check(CLI::Range(2.0, 3600.0));
  experiment->add_option("--seed", exp.seed, "random seed (EMG noise)")->check(CLI::NonNegativeNumber);
  experiment->add_option("--out", exp.out_dir, "directory for report.json, report.md and the files (default ./experiment-NAME-SUBJECT-SEED)");
  experiment->add_option("--record", exp.record_path, "the session's HDF5 recording (default OUT/session.h5)");
  experiment->add_option("--manifest", exp.manifest, "manifest to run (default deploy/sim-knee-NAME.yaml)");
  experiment->add_option("--domain", exp.domain, "DDS domain id (overrides the manifest)")->check(CLI::Range(0, 230));
  experiment->add_option("--set", exp.overrides, "override a service parameter: SERVICE.KEY=VALUE (repeatable)");
  experiment->add_option("--chain", exp.chain, "calibration: EMG chain of the fitted model (karavas, zhu, chen, vantilt)")
      ->check(CLI::IsMember({"karavas", "zhu", "chen", "vantilt"}));
  experiment->add_flag("--no-fit", [&exp](int64_t) { exp.fit = false; }, "calibration: record the session only");
  experiment->add_flag("--record-all", exp.record_all,
                       "record every topic in each run's HDF5 file (default: the 1 kHz streams the analysis reads, "
                       "and every slow topic)");
  experiment->add_flag("--quiet", exp.quiet, "no progress lines");

  auto* calibrate = app.add_subcommand(
      "calibrate", "fit a subject file to a recorded calibration session (runs exo-calibrate; see exoctl calibrate --help)");
  calibrate->prefix_command();  // everything after `calibrate` is exo-calibrate's
  calibrate->set_help_flag();

  CLI11_PARSE(app, argc, argv);
  if (*calibrate) return exo::ctl::run_calibrate(calibrate->remaining());
  // The manifest, or every problem with it said (and nullopt).
  auto load_or_say = [](const std::string& path) {
    std::vector<std::string> errors;
    auto m = exo::ctl::load_manifest(path, errors);
    if (!m) {
      for (const auto& e : errors) std::cerr << e << "\n";
      std::cerr << "exoctl: manifest refused\n";
    }
    return m;
  };
  if (*systemd) {
    const auto m = load_or_say(systemd_path);
    if (!m) return 2;
    std::string why;
    std::error_code ec;
    const auto unit = exo::ctl::systemd_unit(*m, systemd_host, std::filesystem::read_symlink("/proc/self/exe", ec).string(), why);
    if (!unit) {
      std::cerr << "exoctl systemd: " << why << "\n";
      return 2;
    }
    if (systemd_out == "-") {
      std::cout << unit->text;
      return 0;
    }
    const auto path = std::filesystem::path(systemd_out) / unit->file_name;
    std::ofstream f(path);
    f << unit->text;
    if (!f.flush()) {
      std::cerr << "exoctl systemd: cannot write " << path.string() << "\n";
      return 2;
    }
    std::cout << "wrote " << path.string() << "\n";
    return 0;
  }
  if (*config) {
    const auto m = load_or_say(config_path);
    if (!m) return 2;
    if (!config_host.empty() && !m->host(config_host)) {
      std::cerr << "exoctl config: no host '" << config_host << "' in " << config_path << " (hosts: " << m->host_names() << ")\n";
      return 2;
    }
    for (const auto& s : m->services) {
      if (!config_host.empty() && s.host != config_host) continue;
      const exo::ctl::HostSpec& h = *m->host(s.host);
      const exo::rt::DiscoveryConfig d = exo::ctl::discovery_config(*m, h, s.dds);
      std::cout << "# " << s.name << " on " << h.name << " (" << h.address << ", " << h.interface_name << "), " << s.dds
                << ", discovery "
                << (d.multicast ? "multicast" : !d.discovery_server.empty() ? "client of the discovery server " + d.discovery_server : "unicast peers")
                << (m->device.empty() ? "" : ", device " + m->device + " (every writer and reader in DDS partition " + m->device + ")")
                << "\n"
                << exo::rt::vendor_config_xml(*exo::rt::parse_vendor(s.dds), d) << "\n";
    }
    return 0;
  }
  if (*experiment) {
    exp.subject_given = subject_opt->count() > 0;
    exp.trial_s_given = trial_s_opt->count() > 0;
    exp.trials_given = trials_opt->count() > 0;
    return exo::ctl::run_experiment(exp);
  }

  try {
    if (*run || *check) {
      std::vector<std::string> errors;
      const auto m = exo::ctl::load_manifest(*run ? manifest_path : check_path, errors);
      std::optional<exo::ctl::Manifest> mm = m;
      if (mm && !exo::ctl::apply_overrides(*mm, overrides, errors)) mm.reset();
      if (mm && !device_override.empty()) mm->device = device_override;
      if (!mm) {
        for (const auto& e : errors) std::cerr << e << "\n";
        std::cerr << "exoctl: manifest refused, nothing started\n";
        return 2;
      }
      if (*check) {
        std::vector<const exo::ctl::ServiceSpec*> all;
        for (const auto& s : mm->services) all.push_back(&s);
        const int bad = exo::ctl::check_services(*mm, all, run_opt);
        std::cout << check_path << ": " << (bad ? "refused" : "ok") << " (" << mm->services.size() << " services)\n";
        return bad ? 2 : 0;
      }
      run_opt.progress = !quiet;
      return exo::ctl::run_manifest(*mm, run_opt);
    }
    if (*record) {
      // The recorder is its own process (services/recorder); exoctl only hands over.
      std::error_code ec;
      const auto dir = std::filesystem::read_symlink("/proc/self/exe", ec).parent_path();
      std::vector<std::string> args = {(dir / "recorder").string(), "--out", record_out, "--domain",
                                       std::to_string(co.domain), "--dds", co.vendor, "--iface", co.discovery.interface_name,
                                       "--dds-peers", exo::ctl::join(co.discovery.peers)};
      auto add = [&](const char* option, const std::string& value) {
        args.emplace_back(option);
        args.push_back(value);
      };
      if (!co.qos_path.empty()) add("--qos", co.qos_path);
      if (co.discovery.multicast) args.emplace_back("--dds-multicast");
      if (!co.discovery.discovery_server.empty()) add("--dds-discovery-server", co.discovery.discovery_server);
      if (!co.device.empty()) add("--device", co.device);
      if (!record_topics.empty()) add("--topics", record_topics);
      if (record_s > 0) add("--duration", std::to_string(record_s));
      std::vector<char*> argv_c;
      for (auto& a : args) argv_c.push_back(a.data());
      argv_c.push_back(nullptr);
      execv(argv_c[0], argv_c.data());
      std::cerr << "exoctl: cannot execute " << args[0] << ": " << std::strerror(errno) << "\n";
      return 1;
    }
    // Without --device, status and monitor list every device of the domain, and each device's
    // safety state (the supervisor's, keyed by its device).
    if ((*status || *monitor) && co.device.empty()) co.all_devices = true;
    Client client(co);
    if (*status) {
      wait_discovery(wait_s);
      const auto st = client.statuses();
      if (status_json) {
        nlohmann::json j = nlohmann::json::array();
        for (const auto& [key, s] : st)
          j.push_back({{"name", s.name}, {"device", s.device}, {"host", s.host}, {"vendor", s.vendor}, {"pid", s.pid},
                       {"state", exo::ctl::lifecycle_name(s.lifecycle)}, {"cycles", s.cycles}, {"rate_hz", s.rate_hz},
                       {"lateness_p99_us", s.lateness_p99_us}, {"deadline_misses", s.deadline_misses},
                       {"sequence_gaps", s.sequence_gaps}, {"cpu_percent", s.cpu_percent}, {"detail", s.detail},
                       {"inputs", exo::rt::status_inputs(s)}});
        std::cout << j.dump(2) << "\n";
      } else {
        print_status_table(st, std::cout);
        print_safety(client, st, co.all_devices && is_fleet(st), std::cout);
      }
      return 0;
    }
    if (*estop || *reset || *mode || *set) {
      exo_OperatorCommand cmd{};
      cmd.kind = *estop ? exo_kCommandEStop : *reset ? exo_kCommandReset : *mode ? exo_kCommandSetMode : exo_kCommandSetParameter;
      exo::rt::set_string(cmd.operator_name, op_name);
      exo::rt::set_string(cmd.reason, reason);
      if (*mode) {
        exo::rt::set_string(cmd.target, mode_service);
        exo::rt::set_string(cmd.name, mode_name);
      }
      if (*set) {
        exo::rt::set_string(cmd.target, param_service);
        exo::rt::set_string(cmd.name, param_name);
        cmd.value = param_value;
      }
      exo_CommandReply reply{};
      std::string why;
      if (!client.send(cmd, 5.0, reply, why)) {
        std::cerr << "exoctl: " << why << "\n";
        return 3;
      }
      std::cout << (reply.accepted ? "accepted" : "refused") << " by " << reply.responder << ": " << reply.reason << "\n";
      return reply.accepted ? 0 : 1;
    }
    if (*monitor) {
      const int64_t end = monitor_s > 0 ? exo::rt::mono_ns() + static_cast<int64_t>(monitor_s * 1e9) : INT64_MAX;
      wait_discovery(once ? 1.5 : 0.5);
      const bool tty = isatty(STDOUT_FILENO) && !once;
      do {
        if (tty) std::cout << "\x1b[H\x1b[2J";
        std::cout << "exoctl monitor  domain " << co.domain << (co.device.empty() ? "" : "  device " + co.device) << "  " << std::fixed << std::setprecision(1) << "\n\n";
        const auto st = client.statuses();
        print_status_table(st, std::cout);
        const bool fleet = co.all_devices && is_fleet(st);
        std::cout << "\n";
        print_safety(client, st, fleet, std::cout);
        // By time: a late joiner gets each supervisor's history (transient local) in no order.
        auto ev = client.events();
        std::stable_sort(ev.begin(), ev.end(), [](const auto& a, const auto& b) { return a.event.stamp_ns < b.event.stamp_ns; });
        std::cout << "events (last 8 of " << ev.size() << (fleet ? ", every device" : "") << "):\n";
        for (size_t i = ev.size() > 8 ? ev.size() - 8 : 0; i < ev.size(); ++i) {
          const auto& e = ev[i].event;
          const std::time_t t = static_cast<std::time_t>(e.stamp_ns / 1'000'000'000);
          std::cout << "  " << std::put_time(std::localtime(&t), "%H:%M:%S") << "  "
                    << (fleet ? device_label(e.device) + "  " : std::string())
                    << exo::ctl::level_name(e.from_level) << " -> " << exo::ctl::level_name(e.to_level) << "  " << e.cause
                    << " [" << e.source << "] " << e.detail << "\n";
        }
        std::cout << std::flush;
        if (once) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(500));
      } while (exo::rt::mono_ns() < end);
      return 0;
    }
  } catch (const std::exception& ex) {
    std::cerr << "exoctl: " << ex.what() << "\n";
    return 1;
  }
  return 0;
}
