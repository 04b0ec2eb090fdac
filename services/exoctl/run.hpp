#pragma once

#include <nlohmann/json.hpp>

#include <ostream>
#include <string>
#include <vector>

#include "exo/runtime/dds.hpp"
#include "manifest.hpp"

namespace exo::ctl {

struct RunOptions {
  double duration_s = 0.0;  // 0 = until Ctrl-C / SIGTERM
  std::string report_path;
  std::string host;         // run only this host's services; empty = all
  int domain_override = -1;
  std::string work_dir;     // statistics files; default a new /tmp/exoctl-run-XXXXXX
  double startup_timeout_s = 30.0;
  bool progress = true;
  std::string record_path;  // also run a recorder writing every topic to this HDF5 file
  std::vector<std::string> record_topics;  // only these topics (empty: every topic)
  bool overwrite_recording = false;  // replace record_path if it exists (else refused)
};

// How a service of this vendor on this host discovers the others. Only Fast DDS services are
// clients of a discovery server; Cyclone services keep their unicast peers.
rt::DiscoveryConfig discovery_config(const Manifest& manifest, const HostSpec& host, const std::string& vendor);
std::string join(const std::vector<std::string>& items);  // "a,b,c"

int run_manifest(const Manifest& manifest, const RunOptions& options);
// Runs every service with --check-config; returns how many refused their configuration.
int check_services(const Manifest& manifest, const std::vector<const ServiceSpec*>& services, const RunOptions& options);
void print_summary(const nlohmann::json& report, std::ostream& out);

}  // namespace exo::ctl
