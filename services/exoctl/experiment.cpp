#include "experiment.hpp"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <optional>
#include <nlohmann/json.hpp>
#include <sstream>

#include "exo.h"
#include "exo/recording/recording.hpp"
#include "exo/runtime/service.hpp"
#include "manifest.hpp"
#include "run.hpp"

extern char** environ;

namespace exo::ctl {
namespace fs = std::filesystem;
namespace {

// What a run of an experiment records: the 1 kHz streams its analysis reads and every slow topic;
// everything with --record-all. A recorded stream costs a datagram and most of a recorder wake-up
// per cycle, on a loop whose speed is set by such deliveries (README, "Measured on the development
// machine").
// The slow topics are those of the manifest's QoS profile without a period (a profile that does
// not load records everything: the run itself then says what is wrong with it).
std::vector<std::string> recorded_topics(const std::vector<std::string>& streams, const ExperimentOptions& o,
                                         const Manifest& m) {
  if (o.record_all) return {};
  std::vector<std::string> errors;
  const auto profile = rt::QosProfile::load(m.qos_profile, errors);
  if (!profile) return {};
  std::vector<std::string> topics = streams;
  for (const auto& [name, tp] : profile->topics())
    if (tp.qos.period_ns == 0) topics.push_back(name);
  return topics;
}

std::string exe_dir() {
  std::error_code ec;
  return fs::read_symlink("/proc/self/exe", ec).parent_path().string();
}

// Starts a program and waits for it; -1 if it cannot start.
int spawn_and_wait_path(const std::string& program, const std::vector<std::string>& args) {
  std::vector<std::string> all = {program};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (const int rc = posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ); rc != 0) {
    std::cerr << "exoctl: cannot start " << all[0] << ": " << std::strerror(rc) << "\n";
    return -1;
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}
// ... one of the build, next to exoctl.
int spawn_and_wait(const std::string& program, const std::vector<std::string>& args) {
  return spawn_and_wait_path(exe_dir() + "/" + program, args);
}

// The report's line of the run's --set overrides (none: no line), so a reader sees what differed
// from the manifests.
std::string overrides_md(const ExperimentOptions& o) {
  if (o.overrides.empty()) return "";
  std::string line = "Overrides:";
  for (const auto& kv : o.overrides) line += (line.back() == ':' ? " `" : ", `") + kv + "`";
  return line + ".\n\n";
}

// Zhu et al. (seed 002) Table III, for the report's side-by-side.
struct PaperRow {
  const char* subject;
  double sigma_ext, rmse_ext, nrmse_ext, cc_ext, sigma_flex, rmse_flex, nrmse_flex, cc_flex;
};
constexpr PaperRow kZhuTableIII[] = {
    {"s1", 1.3082, 3.5499, 7.21, 0.9848, 1.6899, 3.6735, 6.61, 0.9835},
    {"s2", 1.4216, 2.654, 5.56, 0.9912, 1.5365, 3.0523, 6.25, 0.9865},
    {"s3", 1.3658, 1.8954, 3.25, 0.9956, 1.5672, 2.1256, 5.68, 0.9812},
};

std::string fmt(double v, int precision) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(precision) << v;
  return s.str();
}

double pearson(const std::vector<double>& x, const std::vector<double>& y) {
  const size_t n = std::min(x.size(), y.size());
  if (n < 2) return 0.0;
  double mx = 0, my = 0;
  for (size_t i = 0; i < n; ++i) mx += x[i], my += y[i];
  mx /= static_cast<double>(n), my /= static_cast<double>(n);
  double sxy = 0, sxx = 0, syy = 0;
  for (size_t i = 0; i < n; ++i) {
    sxy += (x[i] - mx) * (y[i] - my);
    sxx += (x[i] - mx) * (x[i] - mx);
    syy += (y[i] - my) * (y[i] - my);
  }
  return sxx > 0 && syy > 0 ? sxy / std::sqrt(sxx * syy) : 0.0;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// Estimate vs the simulated wearer's true muscle torque over a recorded run, paired by sample,
// after `skip_s` (the estimator's filters settling): Zhu Table III's metrics.
nlohmann::json estimate_tracking(const std::string& recording, double skip_s) {
  const auto js = recording::read_topic(recording, "exo/joint_state");
  const auto est = recording::read_topic(recording, "human/estimate");
  std::map<uint64_t, double> truth;
  uint64_t first = UINT64_MAX;
  for (size_t i = 0; i < js.rows(); ++i) {
    const auto& j = js.as<exo_JointState>(i);
    truth[j.source_seq] = j.true_human_torque_nm;
    first = std::min<uint64_t>(first, j.source_seq);
  }
  std::vector<double> xs, ys;
  std::vector<uint64_t> seqs;
  double sq = 0, lo = 1e300, hi = -1e300;
  size_t invalid = 0;
  for (size_t i = 0; i < est.rows(); ++i) {
    const auto& e = est.as<exo_HumanEstimate>(i);
    const auto it = truth.find(e.source_seq);
    if (it == truth.end() || e.source_seq < first + static_cast<uint64_t>(skip_s * 1000.0)) continue;
    if (e.validity != 0) {
      ++invalid;
      continue;
    }
    const double x = e.torque_nm, y = it->second;
    sq += (x - y) * (x - y);
    xs.push_back(x), ys.push_back(y), seqs.push_back(e.source_seq);
    lo = std::min(lo, y), hi = std::max(hi, y);
  }
  const size_t n = xs.size();
  if (n < 2) return {{"samples", n}, {"invalid", invalid}};
  const double rmse = std::sqrt(sq / static_cast<double>(n));
  // How far the estimate runs ahead of the torque (the wearer's electromechanical delay less the
  // chain's filter lag; negative: behind): the shift, in samples of 1 ms, of the best match.
  int lead = 0;
  double best = -2.0;
  for (int shift = -100; shift <= 150; ++shift) {
    std::vector<double> a, b;
    for (size_t i = 0; i < n; ++i)
      if (const auto it = truth.find(seqs[i] + static_cast<uint64_t>(static_cast<int64_t>(shift))); it != truth.end())
        a.push_back(xs[i]), b.push_back(it->second);
    if (a.size() < 2) continue;
    if (const double r = pearson(a, b); r > best) best = r, lead = shift;
  }
  return {{"samples", n},         {"invalid", invalid},
          {"rmse_nm", rmse},      {"nrmse_percent", hi > lo ? 100.0 * rmse / (hi - lo) : 0.0},
          {"correlation", pearson(xs, ys)},
          {"lead_ms", lead},      {"correlation_at_lead", best},
          {"true_range_nm", {lo, hi}}};
}

// A walk of the subject on their calibrated model (deploy/sim-knee-msk.yaml), recorded; the
// estimate's tracking of the true torque into report["walking"].
int walking_check(const ExperimentOptions& o, const fs::path& out, const std::string& subject_file, nlohmann::json& report) {
  const std::string manifest_path = rt::find_deploy_file("sim-knee-msk.yaml");
  std::vector<std::string> errors;
  auto manifest = manifest_path.empty() ? std::nullopt : load_manifest(manifest_path, errors);
  constexpr double kWalkS = 30.0, kSkipS = 3.0;
  const std::vector<std::string> overrides = {
      "exo-sim.subject=" + o.subject, "exo-sim.seed=" + std::to_string(o.seed), "exo-sim.mode=lockstep",
      "exo-sim.stop_after_s=" + fmt(kWalkS, 0), "emg-inference.subject_file=" + fs::absolute(subject_file).string()};
  if (!manifest || !apply_overrides(*manifest, overrides, errors)) {
    for (const auto& e : errors) std::cerr << e << "\n";
    report["walking"] = {{"error", "deploy/sim-knee-msk.yaml not found or refused"}};
    return 2;
  }
  RunOptions run;
  run.progress = !o.quiet;
  run.report_path = (out / "walk-run.json").string();
  run.record_path = (out / "walk.h5").string();
  // estimate_tracking reads the joint states and estimates; with the EMG, the walk can be replayed.
  run.record_topics =
      recorded_topics({rt::topics::kEmgRaw, rt::topics::kJointState, rt::topics::kHumanEstimate}, o, *manifest);
  run.overwrite_recording = true;  // OUT is the experiment's: a rerun replaces its files
  run.domain_override = o.domain;
  std::cout << "\nexoctl experiment calibration: " << kWalkS << " s of walking at 1 km/h on the calibrated model\n" << std::flush;
  const int rc = run_manifest(*manifest, run);
  nlohmann::json w = {{"recording", run.record_path}, {"simulated_s", kWalkS}, {"skipped_s", kSkipS}, {"exit_code", rc}};
  try {
    w["estimate_vs_true_torque"] = estimate_tracking(run.record_path, kSkipS);
  } catch (const std::exception& ex) {
    w["error"] = ex.what();
  }
  report["walking"] = w;
  if (w.contains("estimate_vs_true_torque") && w["estimate_vs_true_torque"].contains("rmse_nm")) {
    const auto& t = w["estimate_vs_true_torque"];
    std::cout << "walking: estimated vs true muscle torque over " << t["samples"].get<size_t>() << " samples: RMSE "
              << fmt(t["rmse_nm"], 2) << " N m, NRMSE " << fmt(t["nrmse_percent"], 2) << " %, r "
              << fmt(t["correlation"], 4) << "; it " << (t["lead_ms"].get<int>() >= 0 ? "leads" : "lags") << " the torque by "
              << std::abs(t["lead_ms"].get<int>()) << " ms (r " << fmt(t["correlation_at_lead"], 4) << " there) (true torque " << fmt(t["true_range_nm"][0], 1) << " .. "
              << fmt(t["true_range_nm"][1], 1) << " N m)\n";
  }
  return rc;
}

int calibration_experiment(const ExperimentOptions& o, const fs::path& out, nlohmann::json& report) {
  const std::string subject_file = (out / (o.subject + ".yaml")).string();
  const std::string cal_json = (out / "calibration.json").string();
  const auto t0 = std::chrono::steady_clock::now();
  const int rc = run_calibrate({report["session"]["recording"].get<std::string>(), "--out", subject_file, "--overwrite",
                                "--report", cal_json, "--chain", o.chain});
  report["calibration_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (rc != 0) {
    report["error"] = "exo-calibrate failed (exit " + std::to_string(rc) + ")";
    return rc < 0 ? 1 : rc;
  }
  nlohmann::json cal;
  std::ifstream(cal_json) >> cal;
  report["calibration"] = cal;
  report["subject_file"] = subject_file;
  report["chain"] = o.chain;
  // Ours beside Zhu's Table III: the held-out trials' metrics per group, and the fitted sigmas.
  nlohmann::json rows = nlohmann::json::array();
  auto param = [&](const std::string& name) {
    for (const auto& p : cal["parameters"])
      if (p["name"] == name) return p["value"].get<double>();
    return std::numeric_limits<double>::quiet_NaN();
  };
  const PaperRow* paper = nullptr;
  for (const auto& r : kZhuTableIII)
    if (o.subject == r.subject) paper = &r;
  for (const auto& [task, group] : {std::pair{"extension-seated", "extensor"}, std::pair{"flexion-standing", "flexor"}}) {
    const auto& t = cal["held_out"]["tasks"].value(task, nlohmann::json::object());
    const auto& c = t.value("calibrated", nlohmann::json::object());
    const auto& n = t.value("nominal", nlohmann::json::object());
    const bool ext = std::string(group) == "extensor";
    nlohmann::json row = {{"group", group},
                          {"task", task},
                          {"sigma", param(ext ? "sigma_extensor" : "sigma_flexor")},
                          {"rmse_nm", c.value("rmse_nm", 0.0)},
                          {"nrmse_percent", c.value("nrmse_percent", 0.0)},
                          {"correlation", c.value("correlation", 0.0)},
                          {"nominal_nrmse_percent", n.value("nrmse_percent", 0.0)}};
    if (paper)
      row["zhu_table_iii"] = {{"sigma", ext ? paper->sigma_ext : paper->sigma_flex},
                              {"rmse_nm", ext ? paper->rmse_ext : paper->rmse_flex},
                              {"nrmse_percent", ext ? paper->nrmse_ext : paper->nrmse_flex},
                              {"correlation", ext ? paper->cc_ext : paper->cc_flex}};
    rows.push_back(row);
  }
  report["table_iii"] = rows;
  std::ostringstream md;
  md << "# Calibration of simulated subject " << o.subject << " (seed " << o.seed << ", EMG chain " << o.chain << ")\n\n"
     << overrides_md(o)
     << "Held-out (odd) trials after fitting the even ones; Zhu et al. Table III beside ours.\n\n"
     << "| group | sigma (ours / Zhu) | RMSE N m (ours / Zhu) | NRMSE % (ours / Zhu) | CC (ours / Zhu) | NRMSE % nominal |\n"
     << "|---|---|---|---|---|---|\n";
  std::cout << "\ncalibration of " << o.subject << ", held-out trials (Zhu et al. Table III beside):\n"
            << "  group      sigma ours/Zhu   RMSE N m ours/Zhu   NRMSE % ours/Zhu   CC ours/Zhu     (nominal NRMSE %)\n";
  for (const auto& r : rows) {
    const bool p = r.contains("zhu_table_iii");
    auto z = [&](const char* k, int prec) { return p ? fmt(r["zhu_table_iii"][k].get<double>(), prec) : std::string("-"); };
    md << "| " << r["group"].get<std::string>() << " | " << fmt(r["sigma"], 4) << " / " << z("sigma", 4) << " | "
       << fmt(r["rmse_nm"], 3) << " / " << z("rmse_nm", 3) << " | " << fmt(r["nrmse_percent"], 2) << " / "
       << z("nrmse_percent", 2) << " | " << fmt(r["correlation"], 4) << " / " << z("correlation", 4) << " | "
       << fmt(r["nominal_nrmse_percent"], 2) << " |\n";
    std::cout << "  " << std::left << std::setw(10) << r["group"].get<std::string>() << std::right << std::setw(8)
              << fmt(r["sigma"], 3) << " / " << std::setw(6) << z("sigma", 3) << std::setw(10) << fmt(r["rmse_nm"], 2)
              << " / " << std::setw(6) << z("rmse_nm", 2) << std::setw(10) << fmt(r["nrmse_percent"], 2) << " / "
              << std::setw(5) << z("nrmse_percent", 2) << std::setw(9) << fmt(r["correlation"], 4) << " / "
              << std::setw(6) << z("correlation", 4) << "   (" << fmt(r["nominal_nrmse_percent"], 2) << ")\n";
  }
  const int walk_rc = walking_check(o, out, subject_file, report);
  if (report["walking"].contains("estimate_vs_true_torque") && report["walking"]["estimate_vs_true_torque"].contains("rmse_nm")) {
    const auto& t = report["walking"]["estimate_vs_true_torque"];
    md << "\nWalking at 1 km/h for " << fmt(report["walking"]["simulated_s"], 0)
       << " s on the calibrated model (first " << fmt(report["walking"]["skipped_s"], 0)
       << " s skipped): estimated vs true muscle torque RMSE " << fmt(t["rmse_nm"], 2) << " N m, NRMSE "
       << fmt(t["nrmse_percent"], 2) << " %, r " << fmt(t["correlation"], 4) << ".\n";
  }
  md << "\nSession " << fmt(report["session"]["seconds"], 1) << " s (" << fmt(report["session"]["simulated_s"], 1)
     << " s simulated, lock-step), calibration " << fmt(report["calibration_s"], 1) << " s. Subject file: `"
     << subject_file << "`.\n";
  std::ofstream(out / "report.md") << md.str();
  if (walk_rc != 0) report["error"] = "the walking check on the calibrated model failed (exit " + std::to_string(walk_rc) + ")";
  return walk_rc;
}

// ---------------------------------------------------------------------------------------------
// Statistics for the reports
// ---------------------------------------------------------------------------------------------

struct MeanSd {
  double mean = 0.0, sd = 0.0;
};
MeanSd mean_sd(const std::vector<double>& v) {
  MeanSd r;
  if (v.empty()) return r;
  for (double x : v) r.mean += x;
  r.mean /= static_cast<double>(v.size());
  if (v.size() > 1) {
    for (double x : v) r.sd += (x - r.mean) * (x - r.mean);
    r.sd = std::sqrt(r.sd / static_cast<double>(v.size() - 1));
  }
  return r;
}

// Regularised incomplete beta I_x(a, b) by its continued fraction (modified Lentz), for the
// t distribution's tail: p = I_{df / (df + t^2)}(df / 2, 1 / 2), two-sided.
double incomplete_beta(double a, double b, double x) {
  if (x <= 0.0) return 0.0;
  if (x >= 1.0) return 1.0;
  if (x > (a + 1.0) / (a + b + 2.0)) return 1.0 - incomplete_beta(b, a, 1.0 - x);
  const double front = std::exp(std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x)) / a;
  constexpr double tiny = 1e-300;
  double f = 1.0, c = 1.0, d = 0.0;
  for (int i = 0; i <= 400; ++i) {
    const int m = i / 2;
    double numerator;
    if (i == 0) numerator = 1.0;
    else if (i % 2 == 0) numerator = (m * (b - m) * x) / ((a + 2.0 * m - 1.0) * (a + 2.0 * m));
    else numerator = -((a + m) * (a + b + m) * x) / ((a + 2.0 * m) * (a + 2.0 * m + 1.0));
    d = 1.0 + numerator * d;
    d = 1.0 / (std::abs(d) < tiny ? tiny : d);
    c = 1.0 + numerator / (std::abs(c) < tiny ? tiny : c);
    const double cd = c * d;
    f *= cd;
    if (std::abs(1.0 - cd) < 1e-12) break;
  }
  return front * (f - 1.0);
}

// Paired t-test of a - b: t, degrees of freedom, two-sided p (NaN with fewer than 2 pairs or no
// spread).
nlohmann::json paired_t_test(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> d;
  for (size_t i = 0; i < a.size() && i < b.size(); ++i) d.push_back(a[i] - b[i]);
  const MeanSd m = mean_sd(d);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (d.size() < 2 || !(m.sd > 0.0)) return {{"pairs", d.size()}, {"t", nan}, {"df", 0}, {"p", nan}};
  const double df = static_cast<double>(d.size() - 1);
  const double t = m.mean / (m.sd / std::sqrt(static_cast<double>(d.size())));
  return {{"pairs", d.size()}, {"t", t}, {"df", df}, {"p", incomplete_beta(0.5 * df, 0.5, df / (df + t * t))}};
}

// One lock-step run of deploy/<manifest> with overrides; its report (null if it did not run).
struct RunResult {
  int rc = 2;
  nlohmann::json report;
  std::string failure;  // why the run does not count ("" = it does)
};
// What estimates the wearer's torque in an experiment's runs, for its report.
std::string emg_model(const ExperimentOptions& o) { return o.subject_file.empty() ? "the manifest's" : o.subject_file; }

// --subject-file: the manifest's emg-inference estimates with the subject's calibrated model (Zhu
// Sec. IV-A: the human joint torque of eq. 18 comes from the subject's calibrated eq. 15), whatever
// EMG model the manifest configures. False, saying why in errors, if there is no such service.
bool use_subject_file(Manifest& m, const std::string& subject_file, std::vector<std::string>& errors) {
  if (subject_file.empty()) return true;
  for (auto& s : m.services)
    if (s.executable == "emg-inference") {
      s.params = {{"model", "seed002-4muscle"}, {"subject_file", fs::absolute(subject_file).string()}};
      return true;
    }
  errors.push_back(m.path + ": --subject-file: the manifest runs no emg-inference service");
  return false;
}

// `streams`: the 1 kHz topics to record (none: no recording).
RunResult run_once(const std::string& manifest_file, std::vector<std::string> overrides, const ExperimentOptions& o,
                   const fs::path& out, const std::string& tag, const std::vector<std::string>& streams) {
  RunResult r;
  const std::string path = o.manifest.empty() ? rt::find_deploy_file(manifest_file) : o.manifest;
  std::vector<std::string> errors;
  auto manifest = path.empty() ? std::nullopt : load_manifest(path, errors);
  overrides.insert(overrides.end(), o.overrides.begin(), o.overrides.end());
  if (!manifest || !use_subject_file(*manifest, o.subject_file, errors) || !apply_overrides(*manifest, overrides, errors)) {
    for (const auto& e : errors) std::cerr << e << "\n";
    r.failure = "deploy/" + manifest_file + " not found or refused";
    return r;
  }
  RunOptions run;
  run.progress = false;
  run.report_path = (out / (tag + ".json")).string();
  if (!streams.empty()) {
    run.record_path = (out / (tag + ".h5")).string();
    run.record_topics = recorded_topics(streams, o, *manifest);
  }
  run.overwrite_recording = true;  // OUT is the experiment's: a rerun replaces its files
  run.domain_override = o.domain;
  // The summary of each run goes to a log file, the experiment's own progress to the terminal.
  std::error_code ec;
  fs::remove(run.report_path, ec);  // a report left by an earlier run must not stand for this one
  std::ofstream log(out / (tag + ".log"));
  auto* old = std::cout.rdbuf(log.rdbuf());
  r.rc = run_manifest(*manifest, run);
  std::cout.rdbuf(old);
  // A run refused before it started writes no report: the failure says why, nothing is parsed.
  if (std::ifstream in(run.report_path); in) r.report = nlohmann::json::parse(in, nullptr, false);
  if (!r.report.is_object()) r.report = nlohmann::json::object();
  const std::string stop = r.report.value("stop_reason", std::string());
  std::vector<std::string> stops;
  for (const auto& e : r.report.value("safety_events", nlohmann::json::array()))
    if (e.value("level", "") == "controlled-stop" || e.value("level", "") == "e-stop")
      stops.push_back(e.value("cause", std::string("?")) + " [" + e.value("source", std::string("?")) + "]");
  if (r.rc != 0 || stop.find("finished") == std::string::npos)
    r.failure = "exit " + std::to_string(r.rc) + ", " + (stop.empty() ? "no report" : stop);
  else if (!stops.empty())
    r.failure = "stopped by the supervisor: " + stops.front();
  if (!r.failure.empty()) {
    for (const auto& s : r.report.value("services", nlohmann::json::array()))
      if (s.value("exit_code", 0) != 0)
        r.failure += "; " + s.value("name", std::string("?")) + " exited " + std::to_string(s.value("exit_code", 0));
  }
  // A cycle the device ran without its answer (the lock-step timeout) depends on the host's
  // timing: the run is not reproducible to the digit, and says so.
  uint64_t timeouts = 0;
  for (const auto& [name, s] : r.report.value("per_service", nlohmann::json::object()).items())
    if (s.contains("device")) timeouts += s["device"].value("lockstep_timeouts", uint64_t{0});
  if (timeouts > 0)
    std::cerr << "experiment: " << tag << ": the device ran " << timeouts
              << " cycle(s) without their answer (lock-step timeout): this run's numbers depend on the host's timing ("
              << (out / (tag + ".json")).string() << ")\n";
  return r;
}

// The streams write_plot_data reads; voluntary plots the wearer's torque only, which the joint
// state carries.
const std::vector<std::string> kPlotStreams = {rt::topics::kJointState, rt::topics::kActuatorCommand};
const std::vector<std::string> kTorquePlotStreams = {rt::topics::kJointState};

// Columns of a recorded run for a plot, from `from_s` for `span_s` (simulated seconds): 1 time,
// 2 knee angle, 3 reference angle (deg), 4-6 the command's three internals, 7 the wearer's true
// torque, 8 the exoskeleton's elastic torque (N m). Without `with_command` (a recording without the
// commands) columns 3-6 are NaN.
bool write_plot_data(const std::string& recording, const fs::path& out, double from_s, double span_s,
                     bool with_command = true) {
  try {
    const auto js = recording::read_topic(recording, "exo/joint_state");
    std::optional<recording::RecordedTopic> cmd;
    if (with_command) cmd = recording::read_topic(recording, "exo/actuator_command");
    std::map<uint64_t, const exo_ActuatorCommand*> by_seq;
    for (size_t i = 0; cmd && i < cmd->rows(); ++i)
      by_seq[cmd->as<exo_ActuatorCommand>(i).source_seq] = &cmd->as<exo_ActuatorCommand>(i);
    if (js.rows() == 0) return false;
    const uint64_t first = js.as<exo_JointState>(0).source_seq;
    std::ofstream f(out);
    f << "# t_s knee_deg reference_deg internal0 internal1 internal2 true_human_torque_nm spring_torque_nm\n";
    for (size_t i = 0; i < js.rows(); ++i) {
      const auto& j = js.as<exo_JointState>(i);
      const double t = static_cast<double>(j.source_seq - first) * 1e-3;
      if (t < from_s || t > from_s + span_s) continue;
      f << t << " " << j.knee_angle_rad * 180.0 / M_PI;
      if (with_command) {
        const auto it = by_seq.find(j.source_seq);
        if (it == by_seq.end()) continue;
        const auto& c = *it->second;
        f << " " << c.reference_angle_rad * 180.0 / M_PI << " " << c.internals[0] << " " << c.internals[1] << " "
          << c.internals[2];
      } else {
        f << " NaN NaN NaN NaN";
      }
      f << " " << j.true_human_torque_nm << " " << j.spring_torque_nm << "\n";
    }
    return true;
  } catch (const std::exception& ex) {
    std::cerr << "exoctl experiment: " << recording << ": " << ex.what() << "\n";
    return false;
  }
}

// gnuplot (Debian's gnuplot-nox) renders `script` to PNG; false if it is missing or fails.
bool gnuplot(const fs::path& dir, const std::string& script) {
  const fs::path file = dir / "plots.gp";
  std::ofstream(file) << script;
  const int rc = spawn_and_wait_path("/usr/bin/gnuplot", {file.string()});
  if (rc != 0) std::cerr << "exoctl experiment: gnuplot failed (exit " << rc << "): plots missing, numbers kept\n";
  return rc == 0;
}

int admittance_experiment(const ExperimentOptions& o, const fs::path& out) {
  const std::vector<double> speeds = o.speeds_kmh.empty() ? std::vector<double>{1.0, 2.0} : o.speeds_kmh;
  nlohmann::json report = {{"experiment", "admittance"}, {"seed", o.seed}, {"trials", o.trials}, {"trial_s", o.trial_s},
                           {"subject", o.subject_given ? o.subject : "default"},
                           {"emg_model", emg_model(o)}, {"overrides", o.overrides}};
  // Chen et al. Sec. V-B: RMSE reference vs actual knee angle, RBFAAC vs FixedAAC.
  report["paper"] = {{"source", "Chen et al. (seed 000) Sec. V-B"},
                     {"rmse_deg", {{"1", {{"rbfaac", 1.56}, {"fixed", 2.99}}}, {"2", {{"rbfaac", 0.92}, {"fixed", 2.74}}}}},
                     {"reduction_pct", {{"1", 47.83}, {"2", 66.42}}}};
  const auto t0 = std::chrono::steady_clock::now();
  int failures = 0, done = 0;
  const int total = static_cast<int>(speeds.size()) * o.trials * 2;
  std::ostringstream md;
  md << "# Admittance: RBFAAC vs FixedAAC (Chen et al. Sec. V-B)\n\n"
     << overrides_md(o)
     << o.trials << " trials of " << fmt(o.trial_s, 0) << " s per controller and speed, lock-step, seed " << o.seed
     << "; RMSE between the reference and the actual knee angle.\n\n"
     << "| speed | RBFAAC RMSE deg (ours / Chen) | FixedAAC RMSE deg (ours / Chen) | reduction % (ours / Chen) | paired t-test |\n"
     << "|---|---|---|---|---|\n";
  std::string plot_script = "set terminal pngcairo size 1000,700\nset grid\n";
  for (double speed : speeds) {
    const std::string key = fmt(speed, speed == std::floor(speed) ? 0 : 1);
    std::vector<double> rmse[2];
    nlohmann::json failed = nlohmann::json::array();
    for (int t = 0; t < o.trials; ++t) {
      for (int c = 0; c < 2; ++c) {
        const std::string ctrl = c == 0 ? "rbfaac" : "fixed-aac";
        const std::string tag = "run-" + key + "kmh-" + ctrl + "-" + std::to_string(t + 1);
        std::vector<std::string> sets = {"exo-sim.mode=lockstep", "exo-sim.speed_kmh=" + fmt(speed, 3),
                                         "exo-sim.seed=" + std::to_string(o.seed * 1000 + t),
                                         "exo-sim.stop_after_s=" + fmt(o.trial_s, 3), "controller.mode=" + ctrl};
        if (o.subject_given) sets.push_back("exo-sim.subject=" + o.subject);
        const auto ts = std::chrono::steady_clock::now();
        const RunResult r = run_once("sim-knee-admittance.yaml", sets, o, out, tag,
                                     t == 0 ? kPlotStreams : std::vector<std::string>{});
        ++done;
        const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count();
        if (r.failure.empty()) {
          rmse[c].push_back(r.report.value("tracking_rmse_deg", 0.0));
          if (!o.quiet)
            std::cout << "admittance: [" << done << "/" << total << "] " << key << " km/h trial " << t + 1 << " " << ctrl
                      << ": RMSE " << fmt(rmse[c].back(), 3) << " deg (" << fmt(took, 1) << " s)\n"
                      << std::flush;
        } else {
          ++failures;
          failed.push_back({{"trial", t + 1}, {"controller", ctrl}, {"why", r.failure}, {"report", (out / (tag + ".json")).string()}});
          std::cerr << "admittance: [" << done << "/" << total << "] " << key << " km/h trial " << t + 1 << " " << ctrl
                    << " FAILED: " << r.failure << " (" << (out / (tag + ".log")).string() << ")\n";
        }
      }
    }
    const MeanSd a = mean_sd(rmse[0]), f = mean_sd(rmse[1]);
    const double reduction = f.mean > 0 ? 100.0 * (f.mean - a.mean) / f.mean : 0.0;
    const nlohmann::json test = paired_t_test(rmse[0], rmse[1]);
    report["rmse_deg"][key] = {{"rbfaac", rmse[0]}, {"fixed", rmse[1]},
                               {"rbfaac_mean", a.mean}, {"rbfaac_sd", a.sd}, {"fixed_mean", f.mean}, {"fixed_sd", f.sd}};
    report["reduction_pct"][key] = reduction;
    report["paired_t_test"][key] = test;
    if (!failed.empty()) report["failed_runs"][key] = failed;
    const auto& paper = report["paper"]["rmse_deg"];
    auto chen = [&](const char* c) { return paper.contains(key) ? fmt(paper[key][c].get<double>(), 2) : std::string("-"); };
    md << "| " << key << " km/h | " << fmt(a.mean, 3) << " +- " << fmt(a.sd, 3) << " / " << chen("rbfaac") << " | "
       << fmt(f.mean, 3) << " +- " << fmt(f.sd, 3) << " / " << chen("fixed") << " | " << fmt(reduction, 1) << " / "
       << (report["paper"]["reduction_pct"].contains(key) ? fmt(report["paper"]["reduction_pct"][key].get<double>(), 2) : "-")
       << " | t = " << (test["t"].is_number() ? fmt(test["t"].get<double>(), 2) : "-")
       << ", p = " << (test["p"].is_number() ? fmt(test["p"].get<double>(), 4) : "-") << " |\n";
    // Plots of trial 1: reference vs actual angle and the adapted parameters over three gait cycles.
    const double cycle_s = 1.14 * std::sqrt(4.5 / speed);  // exo::sim::GaitParams' default cycle
    const double from = std::min(0.5 * o.trial_s, std::max(0.0, o.trial_s - 3.0 * cycle_s));
    for (const char* ctrl : {"rbfaac", "fixed-aac"}) {
      const std::string tag = "run-" + key + "kmh-" + std::string(ctrl) + "-1";
      const std::string data = (out / (tag + ".dat")).string();
      if (!write_plot_data((out / (tag + ".h5")).string(), data, from, 3.0 * cycle_s)) continue;
      plot_script += "set output '" + (out / ("angle-" + key + "kmh-" + ctrl + ".png")).string() + "'\n" +
                     "set title '" + ctrl + " at " + key + " km/h: reference and actual knee angle, three gait cycles'\n" +
                     "set xlabel 'time (s)'\nset ylabel 'knee angle (deg, flexion +)'\n" + "plot '" + data +
                     "' using 1:3 with lines lw 2 title 'reference', '' using 1:2 with lines lw 2 title 'actual'\n";
      if (std::string(ctrl) == "rbfaac")
        plot_script += "set output '" + (out / ("parameters-" + key + "kmh.png")).string() + "'\n" +
                       "set title 'RBFAAC at " + key + " km/h: adapted M_d, C_d, K_d'\nset ylabel 'value'\n" + "plot '" +
                       data + "' using 1:4 with lines lw 2 title 'M_d (kg m^2)', '' using 1:5 with lines lw 2 title 'C_d (N m s/rad)', '' using 1:6 with lines lw 2 title 'K_d (N m/rad)'\n";
    }
  }
  const bool plotted = gnuplot(out, plot_script);
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  double simulated = static_cast<double>(total - failures) * o.trial_s;
  report["seconds"] = took;
  report["simulated_s"] = simulated;
  report["speed_vs_real_time"] = took > 0 ? simulated / took : 0.0;
  report["plots"] = plotted;
  md << "\nTook " << fmt(took, 1) << " s for " << fmt(simulated, 0) << " s simulated (" << fmt(simulated / took, 1)
     << " x real time)." << (failures ? " " + std::to_string(failures) + " runs failed: see report.json." : std::string()) << "\n";
  if (plotted) md << "\nPlots: `angle-<speed>kmh-<controller>.png`, `parameters-<speed>kmh.png`.\n";
  std::ofstream(out / "report.md") << md.str();
  std::ofstream(out / "report.json") << report.dump(2) << "\n";
  std::cout << md.str() << "report " << (out / "report.json").string() << "\n";
  return failures ? 3 : 0;
}

// Zhu et al. (seed 002) Sec. IV-B: the wearer's knee torque RMS (eq. 23) walking without the
// exoskeleton and with it at w = 0, 0.1, 0.2, 0.3, and the assistance efficiency (eq. 24).
int voluntary_experiment(const ExperimentOptions& o, const fs::path& out) {
  const double speed = o.speeds_kmh.empty() ? 3.6 : o.speeds_kmh.front();
  const double trial_s = o.trial_s_given ? o.trial_s : 60.0;
  constexpr int kSkipCycles = 2;  // the walk's start-up transient
  struct Condition {
    std::string key;  // "baseline", "0", "0.1", ...
    double w;
    bool worn;
  };
  const std::vector<Condition> conditions = {{"baseline", 0.0, false}, {"0", 0.0, true}, {"0.1", 0.1, true},
                                             {"0.2", 0.2, true}, {"0.3", 0.3, true}};
  nlohmann::json report = {{"experiment", "voluntary"}, {"seed", o.seed}, {"speed_kmh", speed}, {"condition_s", trial_s},
                           {"subject", o.subject_given ? o.subject : "default"}, {"skipped_gait_cycles", kSkipCycles},
                           {"emg_model", emg_model(o)}, {"overrides", o.overrides}};
  report["paper"] = {{"source", "Zhu et al. (seed 002) Table IV, RMS in N m (eq. 23), efficiency in % (eq. 24), 1 m/s"},
                     {"s1", {{"rms_nm", {{"baseline", 19.1004}, {"0", 20.5269}, {"0.1", 17.0152}, {"0.2", 16.2518}, {"0.3", 15.0040}}},
                             {"efficiency_pct", {{"0", -7.47}, {"0.1", 10.92}, {"0.2", 14.91}, {"0.3", 21.45}}}}},
                     {"s2", {{"rms_nm", {{"baseline", 18.5234}, {"0", 19.6811}, {"0.1", 16.8174}, {"0.2", 15.5004}, {"0.3", 13.8333}}},
                             {"efficiency_pct", {{"0", -6.25}, {"0.1", 9.21}, {"0.2", 16.32}, {"0.3", 25.32}}}}}};
  const auto t0 = std::chrono::steady_clock::now();
  std::map<std::string, std::vector<double>> per_cycle;  // N m, per gait cycle
  double body_mass = 0.0;
  int failures = 0;
  std::string plot_script = "set terminal pngcairo size 1000,700\nset grid\nset xlabel 'time (s)'\n"
                            "set ylabel 'wearer knee torque (N m, flexion +)'\nset output '" +
                            (out / "human-torque.png").string() + "'\nset title 'Wearer torque over three gait cycles, " +
                            fmt(speed, 1) + " km/h'\nplot ";
  const double cycle_s = 1.14 * std::sqrt(4.5 / speed);  // exo::sim::GaitParams' default cycle
  for (size_t i = 0; i < conditions.size(); ++i) {
    const Condition& c = conditions[i];
    const std::string tag = "run-" + c.key;
    std::vector<std::string> sets = {"exo-sim.mode=lockstep", "exo-sim.speed_kmh=" + fmt(speed, 3),
                                     "exo-sim.seed=" + std::to_string(o.seed), "exo-sim.stop_after_s=" + fmt(trial_s, 3),
                                     "exo-sim.exoskeleton=" + std::string(c.worn ? "worn" : "removed"),
                                     "controller.w=" + fmt(c.w, 3)};
    if (o.subject_given) sets.push_back("exo-sim.subject=" + o.subject);
    const auto ts = std::chrono::steady_clock::now();
    const RunResult r = run_once("sim-knee-voluntary.yaml", sets, o, out, tag, kTorquePlotStreams);
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count();
    if (!r.failure.empty()) {
      ++failures;
      report["failed_runs"][c.key] = {{"why", r.failure}, {"report", (out / (tag + ".json")).string()}};
      std::cerr << "voluntary: [" << i + 1 << "/" << conditions.size() << "] " << c.key << " FAILED: " << r.failure << " ("
                << (out / (tag + ".log")).string() << ")\n";
      continue;
    }
    const auto sim = r.report.value("/per_service/exo-sim"_json_pointer, nlohmann::json::object());
    body_mass = sim.value("body_mass_kg", 0.0);
    std::vector<double> cycles = sim.value("human_torque_rms_per_gait_cycle_nm", std::vector<double>{});
    if (cycles.size() > kSkipCycles) cycles.erase(cycles.begin(), cycles.begin() + kSkipCycles);
    per_cycle[c.key] = cycles;
    const MeanSd m = mean_sd(cycles);
    if (!o.quiet)
      std::cout << "voluntary: [" << i + 1 << "/" << conditions.size() << "] " << (c.worn ? "w = " + c.key : c.key)
                << ": wearer torque RMS " << fmt(m.mean, 2) << " +- " << fmt(m.sd, 2) << " N m over " << cycles.size()
                << " gait cycles (" << fmt(took, 1) << " s)\n"
                << std::flush;
    const std::string data = (out / (tag + ".dat")).string();
    if (write_plot_data((out / (tag + ".h5")).string(), data, std::max(0.0, trial_s - 3.0 * cycle_s), 3.0 * cycle_s,
                        o.record_all))
      plot_script += std::string(i ? ", " : "") + "'" + data + "' using 1:7 with lines lw 2 title '" +
                     (c.worn ? "w = " + c.key : std::string("without the exoskeleton")) + "'";
  }
  plot_script += "\n";
  // Efficiency per w against the baseline's mean RMS; its SD over the cycles of that w.
  const MeanSd base = mean_sd(per_cycle["baseline"]);
  std::ostringstream md;
  md << "# Voluntary assistance (Zhu et al. Sec. IV-B)\n\n" << overrides_md(o) << "Walking at " << fmt(speed, 1) << " km/h, " << fmt(trial_s, 0)
     << " s per condition, lock-step, seed " << o.seed << ", subject " << report["subject"].get<std::string>() << " ("
     << fmt(body_mass, 0) << " kg" << (o.subject_file.empty() ? "" : ", estimated with the calibrated model " + o.subject_file)
     << "); the wearer's true muscle torque, RMS per gait cycle (eq. 23; first " << kSkipCycles
     << " cycles skipped), and the efficiency eq. 24 against walking without the exoskeleton.\n\n"
     << "| condition | RMS N m (ours / Zhu s1) | RMS per kg N m/kg | efficiency % (ours / Zhu s1) |\n|---|---|---|---|\n";
  std::string eff_data;
  for (const Condition& c : conditions) {
    if (!per_cycle.count(c.key)) continue;
    const MeanSd m = mean_sd(per_cycle[c.key]);
    report["rms_nm"][c.key] = {{"mean", m.mean}, {"sd", m.sd}, {"per_cycle", per_cycle[c.key]}};
    if (body_mass > 0) report["rms_nm_per_kg"][c.key] = {{"mean", m.mean / body_mass}, {"sd", m.sd / body_mass}};
    std::string eff = "0";
    if (c.worn && base.mean > 0) {
      std::vector<double> e;
      for (double x : per_cycle[c.key]) e.push_back(100.0 * (base.mean - x) / base.mean);
      const MeanSd em = mean_sd(e);
      report["efficiency_pct"][c.key] = em.mean;
      report["efficiency_sd_pct"][c.key] = em.sd;
      eff = fmt(em.mean, 2) + " +- " + fmt(em.sd, 2);
      eff_data += c.key + " " + fmt(em.mean, 4) + " " + fmt(em.sd, 4) + "\n";
    }
    const auto& paper = report["paper"]["s1"];
    md << "| " << (c.worn ? "w = " + c.key : c.key) << " | " << fmt(m.mean, 2) << " +- " << fmt(m.sd, 2) << " / "
       << fmt(paper["rms_nm"][c.key].get<double>(), 2) << " | " << (body_mass > 0 ? fmt(m.mean / body_mass, 4) : "-")
       << " | " << eff << " / "
       << (paper["efficiency_pct"].contains(c.key) ? fmt(paper["efficiency_pct"][c.key].get<double>(), 2) : "0") << " |\n";
  }
  std::ofstream(out / "efficiency.dat") << eff_data;
  plot_script += "set output '" + (out / "efficiency.png").string() +
                 "'\nset title 'Assistance efficiency (Zhu eq. 24)'\nset xlabel 'assistance ratio w'\n"
                 "set ylabel 'efficiency (%)'\nset xrange [-0.05:0.35]\nplot '" +
                 (out / "efficiency.dat").string() + "' using 1:2:3 with yerrorlines lw 2 title 'ours (mean +- SD over cycles)'\n";
  const bool plotted = gnuplot(out, plot_script);
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double simulated = static_cast<double>(conditions.size() - static_cast<size_t>(failures)) * trial_s;
  report["seconds"] = took;
  report["simulated_s"] = simulated;
  report["speed_vs_real_time"] = took > 0 ? simulated / took : 0.0;
  report["plots"] = plotted;
  md << "\nTook " << fmt(took, 1) << " s for " << fmt(simulated, 0) << " s simulated (" << fmt(simulated / took, 1)
     << " x real time)." << (failures ? " " + std::to_string(failures) + " runs failed: see report.json." : std::string())
     << "\n" << (plotted ? "\nPlots: `human-torque.png`, `efficiency.png`.\n" : "");
  std::ofstream(out / "report.md") << md.str();
  std::ofstream(out / "report.json") << report.dump(2) << "\n";
  std::cout << md.str() << "report " << (out / "report.json").string() << "\n";
  return failures ? 3 : 0;
}

// The streams stand_up_samples reads.
const std::vector<std::string> kStandUpStreams = {rt::topics::kJointState, rt::topics::kHumanEstimate,
                                                  rt::topics::kActuatorCommand, rt::topics::kStiffnessSetpoint};

// One sample of a stand-up run, the topics paired by source_seq.
struct StandUpSample {
  // k_ref: the planner's mapping of the STI (Karavas's stiffness reference, the impedance's, not
  // the CompAct-RS spring's 200..800); k_applied: the impedance stiffness the controller used.
  double t_s, knee_deg, equilibrium_deg, sti_nm, k_ref, k_applied, assist_nm, human_nm;
  uint32_t task;  // exo::sim::CalibrationTask of the marker (4 rising, 5 sitting), 0 at rest
  int repetition;
};

std::vector<StandUpSample> stand_up_samples(const std::string& recording) {
  const auto js = recording::read_topic(recording, "exo/joint_state");
  const auto est = recording::read_topic(recording, "human/estimate");
  const auto cmd = recording::read_topic(recording, "exo/actuator_command");
  const auto sp = recording::read_topic(recording, "exo/stiffness_setpoint");
  std::map<uint64_t, const exo_HumanEstimate*> e_by;
  std::map<uint64_t, const exo_ActuatorCommand*> c_by;
  std::map<uint64_t, const exo_StiffnessSetpoint*> s_by;
  for (size_t i = 0; i < est.rows(); ++i) e_by[est.as<exo_HumanEstimate>(i).source_seq] = &est.as<exo_HumanEstimate>(i);
  for (size_t i = 0; i < cmd.rows(); ++i) c_by[cmd.as<exo_ActuatorCommand>(i).source_seq] = &cmd.as<exo_ActuatorCommand>(i);
  for (size_t i = 0; i < sp.rows(); ++i) s_by[sp.as<exo_StiffnessSetpoint>(i).source_seq] = &sp.as<exo_StiffnessSetpoint>(i);
  std::vector<StandUpSample> out;
  if (js.rows() == 0) return out;
  const uint64_t first = js.as<exo_JointState>(0).source_seq;
  for (size_t i = 0; i < js.rows(); ++i) {
    const auto& j = js.as<exo_JointState>(i);
    const auto e = e_by.find(j.source_seq);
    const auto c = c_by.find(j.source_seq);
    const auto s = s_by.find(j.source_seq);
    if (e == e_by.end() || c == c_by.end() || s == s_by.end() || e->second->validity != 0) continue;
    out.push_back({static_cast<double>(j.source_seq - first) * 1e-3, j.knee_angle_rad * 180.0 / M_PI,
                   c->second->reference_angle_rad * 180.0 / M_PI, e->second->stiffness_index,
                   s->second->requested_nm_per_rad, c->second->internals[1], j.spring_torque_nm,
                   j.true_human_torque_nm, j.marker >> 24, static_cast<int>(j.marker & 0xfffu) - 1});
  }
  return out;
}

// Karavas et al. (seed 001) Sec. V-B: standing up with tele-impedance. A first run with the
// exoskeleton transparent measures the subject's STI range on the task (Karavas: the STI at the
// minimum and maximum co-contraction), mapped onto 0..200 N m/rad for the second run.
int tele_impedance_experiment(const ExperimentOptions& o, const fs::path& out) {
  const int repetitions = o.trials_given ? o.trials : 3;
  nlohmann::json report = {{"experiment", "tele-impedance"}, {"seed", o.seed}, {"stand_ups", repetitions},
                           {"subject", o.subject_given ? o.subject : "default"},
                           {"emg_model", emg_model(o)}, {"overrides", o.overrides}};
  report["paper"] = {{"source", "Karavas et al. (seed 001) Sec. V-B, Fig. 9-10"},
                     {"stiffness_range_nm_per_rad", {0, 200}},
                     {"assist_torque_nm", 20},
                     {"k_f", 0.04},
                     {"dead_band_nm", 1.0},
                     {"finding", "the stiffness reference follows the STI while standing up; assistive torques around 20 N m"}};
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::string> common = {"exo-sim.mode=lockstep", "exo-sim.scenario=stand-up",
                                     "exo-sim.stand_up_repetitions=" + std::to_string(repetitions),
                                     "exo-sim.seed=" + std::to_string(o.seed)};
  if (o.subject_given) common.push_back("exo-sim.subject=" + o.subject);
  double simulated = 0.0;
  auto fail = [&](const std::string& tag, const RunResult& r) {
    report["failed_runs"][tag] = {{"why", r.failure}, {"report", (out / (tag + ".json")).string()}};
    std::cerr << "tele-impedance: " << tag << " FAILED: " << r.failure << " (" << (out / (tag + ".log")).string() << ")\n";
    std::ofstream(out / "report.json") << report.dump(2) << "\n";
    return 3;
  };

  // 1. The subject's STI range on the task, the exoskeleton transparent.
  std::vector<std::string> sets = common;
  sets.push_back("controller.mode=transparent");
  sets.push_back("controller.assist=tele-impedance");
  if (!o.quiet) std::cout << "tele-impedance: [1/2] STI range, exoskeleton transparent\n" << std::flush;
  const RunResult range_run = run_once("sim-knee-tele-impedance.yaml", sets, o, out, "run-sti-range", kStandUpStreams);
  if (!range_run.failure.empty()) return fail("run-sti-range", range_run);
  simulated += range_run.report.value("cycles", 0.0) * 1e-3;
  std::vector<double> sti;
  for (const auto& s : stand_up_samples((out / "run-sti-range.h5").string())) sti.push_back(s.sti_nm);
  const double sti_lo = percentile(sti, 0.01), sti_hi = percentile(sti, 0.99);
  report["sti_range_nm"] = {{"p1", sti_lo}, {"p99", sti_hi}, {"samples", sti.size()}};
  if (!(sti_hi > sti_lo)) {
    RunResult r;
    r.failure = "no STI range measured (p1 " + fmt(sti_lo, 2) + ", p99 " + fmt(sti_hi, 2) + " N m)";
    return fail("run-sti-range", r);
  }

  // 2. Tele-impedance on that range.
  sets = common;
  sets.push_back("stiffness-planner.interval_sti_min_nm=" + fmt(sti_lo, 4));
  sets.push_back("stiffness-planner.interval_sti_max_nm=" + fmt(sti_hi, 4));
  if (!o.quiet)
    std::cout << "tele-impedance: [2/2] tele-impedance, STI " << fmt(sti_lo, 1) << ".." << fmt(sti_hi, 1)
              << " N m onto 0..200 N m/rad\n" << std::flush;
  const RunResult r = run_once("sim-knee-tele-impedance.yaml", sets, o, out, "run-tele-impedance", kStandUpStreams);
  if (!r.failure.empty()) return fail("run-tele-impedance", r);
  simulated += r.report.value("cycles", 0.0) * 1e-3;
  const auto samples = stand_up_samples((out / "run-tele-impedance.h5").string());

  // While rising (marker task 4): the stiffness reference against the STI, the actual stiffness
  // against the reference, the assistive (elastic) torque's peak per stand-up.
  std::vector<double> s_rise, kref_rise, kact_rise;
  std::map<int, double> peak_per_rep;
  std::ofstream dat(out / "tele-impedance.dat");
  dat << "# t_s knee_deg equilibrium_deg sti_nm k_ref_nm_per_rad k_applied_nm_per_rad assist_nm human_nm task\n";
  for (const auto& s : samples) {
    dat << s.t_s << " " << s.knee_deg << " " << s.equilibrium_deg << " " << s.sti_nm << " " << s.k_ref << " "
        << s.k_applied << " " << s.assist_nm << " " << s.human_nm << " " << s.task << "\n";
    if (s.task != 4) continue;
    s_rise.push_back(s.sti_nm), kref_rise.push_back(s.k_ref), kact_rise.push_back(s.k_applied);
    double& peak = peak_per_rep[s.repetition];
    peak = std::max(peak, std::abs(s.assist_nm));
  }
  std::vector<double> peaks;
  for (const auto& [rep, p] : peak_per_rep) peaks.push_back(p);
  const MeanSd pk = mean_sd(peaks);
  const double corr = pearson(kref_rise, s_rise), corr_actual = pearson(kact_rise, kref_rise);
  report["peak_assist_nm"] = peaks.empty() ? 0.0 : *std::max_element(peaks.begin(), peaks.end());
  report["peak_assist_per_stand_up_nm"] = {{"mean", pk.mean}, {"sd", pk.sd}, {"values", peaks}};
  report["stiffness_reference_vs_sti_correlation"] = corr;
  report["applied_vs_reference_stiffness_correlation"] = corr_actual;
  report["rising_samples"] = s_rise.size();
  report["run_reports"] = {(out / "run-sti-range.json").string(), (out / "run-tele-impedance.json").string()};

  const std::string d = (out / "tele-impedance.dat").string();
  const bool plotted = gnuplot(
      out, "set terminal pngcairo size 1000,1000\nset grid\nset output '" + (out / "tele-impedance.png").string() +
               "'\nset multiplot layout 3,1 title 'Standing up with tele-impedance (Karavas Sec. V-B)'\n"
               "set ylabel 'N m/rad'\nset y2label 'STI (N m)'\nset y2tics\nplot '" + d +
               "' using 1:5 with lines lw 2 title 'stiffness reference', '" + d +
               "' using 1:6 with lines title 'impedance stiffness applied', '" + d +
               "' using 1:4 axes x1y2 with lines title 'STI'\nunset y2label\nunset y2tics\n"
               "set ylabel 'deg'\nplot '" + d + "' using 1:2 with lines lw 2 title 'knee angle', '" + d +
               "' using 1:3 with lines title 'equilibrium (eq. 14)'\n"
               "set xlabel 'time (s)'\nset ylabel 'N m'\nplot '" + d +
               "' using 1:7 with lines lw 2 title 'assistive torque (elastic)', '" + d +
               "' using 1:8 with lines title 'wearer torque (true)'\nunset multiplot\n");
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  report["seconds"] = took;
  report["simulated_s"] = simulated;
  report["speed_vs_real_time"] = took > 0 ? simulated / took : 0.0;
  report["plots"] = plotted;
  std::ostringstream md;
  md << "# Tele-impedance while standing up (Karavas et al. Sec. V-B)\n\n" << overrides_md(o) << repetitions
     << " stand-ups, lock-step, seed " << o.seed << ", subject " << report["subject"].get<std::string>()
     << "; the STI range on the task from a run with the exoskeleton transparent (1st..99th percentile "
     << fmt(sti_lo, 2) << ".." << fmt(sti_hi, 2) << " N m), mapped onto 0..200 N m/rad.\n\n"
     << "| while rising | ours | Karavas |\n|---|---|---|\n"
     << "| stiffness reference vs STI, correlation | " << fmt(corr, 3) << " | follows the STI (Fig. 9) |\n"
     << "| applied impedance stiffness vs reference, correlation | " << fmt(corr_actual, 3) << " | - |\n"
     << "| peak assistive torque, N m | " << fmt(report["peak_assist_nm"].get<double>(), 1) << " (per stand-up "
     << fmt(pk.mean, 1) << " +- " << fmt(pk.sd, 1) << ") | around 20 |\n\n"
     << "Took " << fmt(took, 1) << " s for " << fmt(simulated, 0) << " s simulated (" << fmt(simulated / took, 1)
     << " x real time).\n" << (plotted ? "\nPlot: `tele-impedance.png`.\n" : "");
  std::ofstream(out / "report.md") << md.str();
  std::ofstream(out / "report.json") << report.dump(2) << "\n";
  std::cout << md.str() << "report " << (out / "report.json").string() << "\n";
  return 0;
}

// The manifest with overrides, once it and every service's configuration are accepted (a bad
// subject or option is named before anything starts); nullopt after saying why.
std::optional<Manifest> checked_manifest(const std::string& path, const std::vector<std::string>& overrides,
                                         const std::string& subject_file = {}) {
  std::vector<std::string> errors;
  auto m = load_manifest(path, errors);
  if (m && !(use_subject_file(*m, subject_file, errors) && apply_overrides(*m, overrides, errors))) m.reset();
  std::vector<const ServiceSpec*> all;
  if (m)
    for (const auto& s : m->services) all.push_back(&s);
  if (!m || check_services(*m, all, RunOptions{}) != 0) {
    for (const auto& e : errors) std::cerr << e << "\n";
    std::cerr << "exoctl experiment: configuration refused, nothing started\n";
    return std::nullopt;
  }
  return m;
}

}  // namespace

std::vector<std::string> experiment_names() { return {"calibration", "admittance", "voluntary", "tele-impedance"}; }

int run_calibrate(const std::vector<std::string>& args) { return spawn_and_wait("exo-calibrate", args); }

int run_experiment(const ExperimentOptions& o) {
  const auto names = experiment_names();
  if (std::find(names.begin(), names.end(), o.name) == names.end()) {
    std::string list;
    for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
    std::cerr << "exoctl experiment: unknown experiment '" << o.name << "' (known: " << list << ")\n";
    return 2;
  }
  const std::string manifest_path =
      o.manifest.empty() ? rt::find_deploy_file("sim-knee-" + o.name + ".yaml") : o.manifest;
  if (manifest_path.empty()) {
    std::cerr << "exoctl experiment: deploy/sim-knee-" << o.name << ".yaml not found: pass --manifest\n";
    return 2;
  }
  const fs::path out_early = o.out_dir.empty() ? fs::path("experiment-" + o.name + "-" + std::to_string(o.seed)) : fs::path(o.out_dir);
  if (o.name == "admittance" || o.name == "voluntary" || o.name == "tele-impedance") {
    for (double v : o.speeds_kmh)
      if (!(v >= 0.1 && v <= 6.0)) {
        std::cerr << "exoctl experiment " << o.name << ": --speed " << v << ": out of range 0.1..6 km/h (the simulator's gait model)\n";
        return 2;
      }
    std::error_code ec;
    fs::create_directories(out_early, ec);
    if (ec) {
      std::cerr << "exoctl experiment: cannot create " << out_early << ": " << ec.message() << "\n";
      return 2;
    }
    // The manifest and every service's configuration first: a bad subject is named before anything starts.
    std::vector<std::string> sets = o.overrides;
    if (o.subject_given) sets.push_back("exo-sim.subject=" + o.subject);
    if (!o.subject_file.empty() && !o.subject_given) {
      std::cerr << "exoctl experiment " << o.name << ": --subject-file " << o.subject_file
                << ": needs --subject (the simulated subject the file was calibrated on)\n";
      return 2;
    }
    if (!checked_manifest(manifest_path, sets, o.subject_file)) return 2;
    if (o.subject_given && o.subject_file.empty() && !o.quiet)
      std::cout << "exoctl experiment " << o.name << ": note: " << o.subject << " walks with their own muscles, but the "
                << "manifest's EMG model estimates their torque (its gains are the default wearer's); for Zhu's pipeline "
                << "calibrate first (exoctl experiment calibration --subject " << o.subject << " --out cal-" << o.subject
                << ") and pass --subject-file cal-" << o.subject << "/" << o.subject << ".yaml\n";
    if (o.name == "tele-impedance") return tele_impedance_experiment(o, out_early);
    return o.name == "admittance" ? admittance_experiment(o, out_early) : voluntary_experiment(o, out_early);
  }
  if (!o.subject_file.empty()) {
    std::cerr << "exoctl experiment calibration: --subject-file is for admittance, voluntary and tele-impedance (calibration "
                 "writes the subject file)\n";
    return 2;
  }
  std::vector<std::string> overrides = {"exo-sim.subject=" + o.subject, "exo-sim.seed=" + std::to_string(o.seed),
                                        "exo-sim.mode=lockstep"};
  overrides.insert(overrides.end(), o.overrides.begin(), o.overrides.end());
  auto manifest = checked_manifest(manifest_path, overrides);
  if (!manifest) return 2;
  const fs::path out = o.out_dir.empty() ? fs::path("experiment-" + o.name + "-" + o.subject + "-" + std::to_string(o.seed))
                                         : fs::path(o.out_dir);
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) {
    std::cerr << "exoctl experiment: cannot create " << out << ": " << ec.message() << "\n";
    return 2;
  }
  RunOptions run;
  run.progress = !o.quiet;
  run.report_path = (out / "run.json").string();
  run.record_path = o.record_path.empty() ? (out / "session.h5").string() : o.record_path;
  run.record_topics = recorded_topics({rt::topics::kEmgRaw, rt::topics::kJointState}, o, *manifest);  // exo-calibrate's
  run.overwrite_recording = o.record_path.empty();  // a --record file of the user's is not replaced
  run.domain_override = o.domain;
  std::cout << "exoctl experiment " << o.name << ": subject " << o.subject << ", seed " << o.seed << ", "
            << manifest_path << " -> " << out.string() << "\n"
            << std::flush;
  const auto t0 = std::chrono::steady_clock::now();
  const int rc = run_manifest(*manifest, run);
  const double session_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  nlohmann::json run_report;
  std::ifstream(run.report_path) >> run_report;
  nlohmann::json report = {{"experiment", o.name}, {"subject", o.subject}, {"seed", o.seed}, {"manifest", manifest_path}, {"overrides", o.overrides}};
  const double cycles = run_report.value("cycles", 0.0);
  report["session"] = {{"recording", run.record_path}, {"seconds", session_s}, {"simulated_s", cycles * 1e-3},
                       {"exit_code", rc}, {"stop_reason", run_report.value("stop_reason", std::string())},
                       {"run_report", run.report_path}};
  int result = rc;
  // The session counts only if the protocol ran to its end (the simulator finished it).
  const auto protocol = run_report.value("/per_service/exo-sim/protocol"_json_pointer, nlohmann::json());
  if (rc != 0 || !protocol.is_object() || !protocol.value("completed", false)) {
    report["error"] = "the session did not complete its protocol (exoctl run exit " + std::to_string(rc) + ", " +
                      report["session"]["stop_reason"].get<std::string>() + "); what it recorded is in " + run.record_path;
    result = rc ? rc : 3;
  } else if (o.fit && o.name == "calibration") {
    result = calibration_experiment(o, out, report);
  }
  std::ofstream(out / "report.json") << report.dump(2) << "\n";
  std::cout << "exoctl experiment " << o.name << ": " << (result == 0 ? "done" : "FAILED") << " in " << std::fixed
            << std::setprecision(1)
            << session_s + report.value("calibration_s", 0.0) << " s; report " << (out / "report.json").string() << "\n";
  if (report.contains("error")) std::cerr << "exoctl experiment: " << report["error"].get<std::string>() << "\n";
  return result;
}

}  // namespace exo::ctl
