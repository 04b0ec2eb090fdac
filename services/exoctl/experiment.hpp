// exoctl experiment NAME and exoctl calibrate: protocols run through the real processes (a
// manifest of deploy/, lock-step), then the offline analysis of what they recorded.
#pragma once

#include <string>
#include <vector>

namespace exo::ctl {

struct ExperimentOptions {
  std::string name;          // "calibration"
  std::string subject = "s1";
  long seed = 1;
  std::string out_dir;       // default ./experiment-NAME-SUBJECT-SEED
  std::string record_path;   // default OUT/session.h5
  std::string manifest;      // default deploy/sim-knee-<name>.yaml
  int domain = -1;           // default the manifest's
  bool fit = true;           // calibration: also run exo-calibrate on the session
  // calibration: the EMG chain of the fitted model. Karavas's 6 Hz envelope by default: Zhu's own
  // (1 Hz) fits the slow protocol as well but lags gait by ~0.2 s once the model runs online.
  std::string chain = "karavas";
  bool quiet = false;
  // Record every topic, not only the 1 kHz streams the analysis reads.
  bool record_all = false;
  std::vector<std::string> overrides;  // more SERVICE.KEY=VALUE
  // admittance: the walking speeds (default 1 and 2 km/h, Chen's), trials per controller and
  // speed, and each trial's simulated duration (Chen: 5 trials of 3 min). voluntary: one speed
  // (default 3.6 km/h, Zhu's 1 m/s) and the duration of each condition.
  std::vector<double> speeds_kmh;
  int trials = 5;
  double trial_s = 180.0;
  // admittance, voluntary, tele-impedance: estimate with this subject's calibrated
  // musculoskeletal model (the file `experiment calibration` writes) in place of the manifest's
  // EMG model. Empty: the manifest's.
  std::string subject_file;
  bool subject_given = false;
  bool trial_s_given = false;  // voluntary: 60 s unless given
  bool trials_given = false;   // tele-impedance: 3 stand-ups unless given
};

// The experiments `exoctl experiment` knows, for its help and its error.
std::vector<std::string> experiment_names();
int run_experiment(const ExperimentOptions& options);

// Runs exo-calibrate (next to exoctl) with these arguments; its exit code.
int run_calibrate(const std::vector<std::string>& args);

}  // namespace exo::ctl
