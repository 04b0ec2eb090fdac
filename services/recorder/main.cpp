// recorder: writes the topics of a run to HDF5, one table per topic (exo_recording).
//
// An observer: its readers are not required (it never holds up the stack's start), and nothing
// it does can slow the DDS receive path. Each reader callback copies the sample and its receive
// time into that topic's preallocated single-producer/single-consumer ring and returns (no lock,
// no allocation); one writer thread drains the rings into the file every 5 ms and flushes the
// file every --flush-ms (default 500 ms). A full ring drops the sample and counts an overflow:
// with 4096 samples per topic the writer thread would have to stall for 4 s at 1 kHz.
//
// At a clean stop (SIGTERM, SIGINT, --duration) the readers are deleted first, the rings drained,
// the file finished with its summary attributes (per-topic counts, sequence gaps, overflows, the
// services seen and their vendors), and the statistics written (--stats-out).
#include <sys/stat.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <fstream>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "exo/recording/recording.hpp"
#include "exo/recording/spsc_ring.hpp"
#include "exo/runtime/clock.hpp"
#include "exo/runtime/log.hpp"
#include "exo/runtime/service.hpp"
#include "exo_hdf5_types.hpp"

namespace {

using exo::recording::Recording;
using exo::recording::SpscRing;

constexpr int64_t kDrainPeriodNs = 5'000'000;  // writer thread wake-up: 5 samples per 1 kHz topic
constexpr size_t kMaxManifestBytes = 1
                                     << 20;  // a manifest is a few KB; refuse to embed a huge file

template <class M>
struct Stamped {
  M sample;
  int64_t received_ns;  // CLOCK_MONOTONIC on arrival in the runtime
};

// One recorded topic: its reader, ring and counters, seen through a type-free interface by the
// writer thread and the shutdown code.
class TopicPipe {
 public:
  virtual ~TopicPipe() = default;
  // Writer thread: appends every waiting sample to the file; returns how many.
  virtual size_t drain(Recording& rec) = 0;
  // Deletes the reader (the middleware waits for a running callback); counters stay.
  virtual void stop() = 0;
  virtual int32_t matched_writers() const = 0;
  uint64_t received() const { return received_.load(std::memory_order_relaxed); }
  uint64_t overflows() const { return overflows_.load(std::memory_order_relaxed); }
  // source_seq values missing before the recorder (the runtime's cycle monitor, 1 kHz topics).
  uint64_t sequence_gaps() const { return telemetry_ ? telemetry_->monitor.sequence_gaps() : 0; }

 protected:
  std::atomic<uint64_t> received_{0};
  std::atomic<uint64_t> overflows_{0};
  std::shared_ptr<const exo::rt::ReaderTelemetry> telemetry_;
};

template <class M>
class TypedPipe final : public TopicPipe {
 public:
  TypedPipe(exo::rt::Service& svc, const std::string& topic, size_t index, size_t ring_samples)
      : index_(index), ring_(ring_samples) {
    // required = false: an observer; exoctl and the services never wait for the recorder.
    reader_ = svc.reader<M>(
        topic.c_str(), [this](const M& s, const exo::rt::SampleMeta& meta) { on_sample(s, meta); },
        {}, false);
    telemetry_ = reader_.raw().telemetry();
  }
  size_t drain(Recording& rec) override {
    return ring_.drain([&](const Stamped<M>& s) { rec.append(index_, &s.sample, s.received_ns); });
  }
  void stop() override { reader_ = exo::rt::Reader<M>(); }
  int32_t matched_writers() const override { return reader_ ? reader_.raw().matched_writers() : 0; }

 private:
  // Middleware thread (one at a time per reader: the runtime's readers decode into one buffer),
  // so this is the ring's single producer. One copy, no lock, no allocation.
  void on_sample(const M& s, const exo::rt::SampleMeta& meta) noexcept {
    received_.fetch_add(1, std::memory_order_relaxed);
    if (!ring_.try_push(Stamped<M>{s, meta.received_mono_ns}))
      overflows_.fetch_add(1, std::memory_order_relaxed);
  }

  const size_t index_;
  SpscRing<Stamped<M>> ring_;  // before reader_: must exist before the first callback
  exo::rt::Reader<M> reader_;
};

// The message types come from the IDL's one list (generated); MessageType<> from messages.hpp.
std::unique_ptr<TopicPipe> make_pipe(const std::string& type_name, exo::rt::Service& svc,
                                     const std::string& topic, size_t index, size_t ring_samples) {
#define EXO_RECORDER_PIPE(CType, Name) \
  if (type_name == Name) return std::make_unique<TypedPipe<CType>>(svc, topic, index, ring_samples);
  EXO_HDF5_FOR_EACH_TYPE(EXO_RECORDER_PIPE)
#undef EXO_RECORDER_PIPE
  return nullptr;
}

struct RecorderOptions {
  std::string out;
  std::vector<std::string> topics;  // empty = every topic of the QoS profile
  double duration_s = 0.0;          // 0 = until SIGTERM / SIGINT
  std::string manifest;
  int64_t flush_ms = 500;
  size_t ring_samples = 4096;
  bool overwrite = false;
};

// The topics to record, from the profile, or every error in words.
std::vector<exo::recording::TopicSpec> resolve_topics(const exo::rt::QosProfile& profile,
                                                      const std::vector<std::string>& wanted,
                                                      std::vector<std::string>& errors) {
  std::vector<exo::recording::TopicSpec> out;
  std::vector<std::string> names = wanted;
  if (names.empty())
    for (const auto& [name, tp] : profile.topics()) names.push_back(name);
  std::string declared;
  for (const auto& [name, tp] : profile.topics()) declared += (declared.empty() ? "" : ", ") + name;
  std::set<std::string> seen;
  for (const auto& name : names) {
    if (!seen.insert(name).second) {
      errors.push_back("--topics: '" + name + "' given twice");
      continue;
    }
    const auto it = profile.topics().find(name);
    if (it == profile.topics().end()) {
      errors.push_back("--topics: unknown topic '" + name + "' (" + profile.source() +
                       " declares: " + declared + ")");
      continue;
    }
    const exo::rt::TopicProfile& tp = it->second;
    if (!exo::recording::known_type(tp.type_name)) {
      errors.push_back("topic '" + name + "': type " + tp.type_name +
                       " is not defined in idl/exo.idl");
      continue;
    }
    exo::recording::TopicSpec s;
    s.topic = name;
    s.type_name = tp.type_name;
    s.qos_class = tp.qos_class;
    s.cycle_monitor = tp.qos.cycle_monitor;
    out.push_back(s);
  }
  return out;
}

std::string read_manifest(const std::string& path, std::string& why_not) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    why_not = "not readable";
    return {};
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  if (text.size() > kMaxManifestBytes) {
    why_not = "larger than 1 MiB";
    return {};
  }
  return text;
}

uint64_t file_bytes(const std::string& path) {
  struct stat st {};
  return stat(path.c_str(), &st) == 0 ? static_cast<uint64_t>(st.st_size) : 0;
}

}  // namespace

int main(int argc, char** argv) {
  exo::rt::ServiceCommandLine cli(
      "recorder: records the topics of a run to HDF5 (one table per topic)");
  RecorderOptions ro;
  cli.app
      .add_option("--out", ro.out, "HDF5 file to write (refused if it exists, unless --overwrite)")
      ->required();
  cli.app
      .add_option("--topics", ro.topics,
                  "topics to record (default: every topic of the QoS profile)")
      ->delimiter(',');
  cli.app.add_option("--duration", ro.duration_s, "seconds to record (0 = until SIGTERM/SIGINT)")
      ->check(CLI::NonNegativeNumber);
  cli.app.add_option("--manifest", ro.manifest,
                     "manifest of the run, stored in the file (text and path)");
  cli.app
      .add_option("--flush-ms", ro.flush_ms,
                  "flush the file this often (ms): a kill loses at most this much")
      ->check(CLI::Range(10, 60000));
  cli.app
      .add_option("--ring-size", ro.ring_samples,
                  "samples buffered per topic between DDS and the file")
      ->check(CLI::Range(16, 1 << 20));
  cli.app.add_flag("--overwrite", ro.overwrite, "replace an existing --out file");
  if (const int code = cli.parse(argc, argv, "recorder"); code >= 0) return code;
  const auto& common = cli.common;

  // Everything checkable before touching DDS: the profile, the topics, the output path.
  std::vector<std::string> errors;
  const std::string qos_path =
      common.qos_path.empty() ? exo::rt::find_deploy_file("qos.yaml") : common.qos_path;
  std::optional<exo::rt::QosProfile> profile;
  if (qos_path.empty())
    errors.push_back("no QoS profile: pass --qos deploy/qos.yaml");
  else
    profile = exo::rt::QosProfile::load(qos_path, errors);
  std::vector<exo::recording::TopicSpec> topics;
  if (profile) topics = resolve_topics(*profile, ro.topics, errors);
  if (const std::string e = exo::recording::check_output_path(ro.out, ro.overwrite); !e.empty())
    errors.push_back("--out " + e +
                     (e.ends_with("already exists") ? " (pass --overwrite to replace it)" : ""));
  if (profile && topics.empty() && errors.empty()) errors.push_back("no topics to record");
  if (!errors.empty()) return exo::rt::report_config_errors(common.name, errors);
  if (cli.check_only) return 0;

  int exit_code = 0;
  try {
    exo::rt::Service::install_signal_handlers();
    exo::rt::Service svc("recorder", common);

    exo::recording::FileInfo info;
    info.start_realtime_ns = exo::rt::realtime_ns();
    info.start_mono_ns = exo::rt::mono_ns();
    info.manifest_path = ro.manifest;
    if (!ro.manifest.empty()) {
      std::string why_not;
      info.manifest_text = read_manifest(ro.manifest, why_not);
      if (!why_not.empty())
        exo::rt::log_warn("{}: manifest {} {}: its path only is stored", svc.name(), ro.manifest,
                          why_not);
    }
    info.qos_profile_path = svc.qos().source();
    info.recorder_name = svc.name();
    info.recorder_host = svc.options().host;
    info.recorder_vendor = exo::rt::vendor_name(svc.vendor());
    info.dds_domain = common.domain;
    info.flush_interval_ms = ro.flush_ms;
    Recording rec = Recording::create(ro.out, topics, info, {ro.overwrite});

    // Rings and readers; samples may arrive from here on and wait in the rings.
    std::vector<std::unique_ptr<TopicPipe>> pipes;
    for (size_t i = 0; i < topics.size(); ++i) {
      auto p = make_pipe(topics[i].type_name, svc, topics[i].topic, i, ro.ring_samples);
      if (!p)
        throw std::runtime_error("topic " + topics[i].topic + ": no reader for type " +
                                 topics[i].type_name);
      pipes.push_back(std::move(p));
    }

    // The writer thread: the only one touching the file until it is joined.
    std::atomic<bool> writer_stop{false};
    std::string writer_error;
    std::atomic<uint64_t> rows_written{0};
    std::thread writer([&] {
      try {
        const int64_t flush_ns = ro.flush_ms * 1'000'000;
        int64_t next_flush = exo::rt::mono_ns() + flush_ns;
        int64_t next_wake = exo::rt::mono_ns();
        for (;;) {
          const bool last = writer_stop.load(std::memory_order_acquire);
          const int64_t t0 = exo::rt::mono_ns();
          size_t n = 0;
          for (auto& p : pipes) n += p->drain(rec);
          if (last || t0 >= next_flush) {
            rec.flush();
            next_flush = t0 + flush_ns;
          }
          rows_written.fetch_add(n, std::memory_order_relaxed);
          svc.stats().cycles.fetch_add(n, std::memory_order_relaxed);
          svc.stats().compute.record_ns(exo::rt::mono_ns() - t0);
          if (last) break;
          next_wake += kDrainPeriodNs;
          const int64_t now = exo::rt::mono_ns();
          if (next_wake < now) next_wake = now;  // after a long flush, do not spin to catch up
          exo::rt::sleep_until_mono(next_wake);
          svc.stats().lateness.record_ns(exo::rt::mono_ns() - next_wake);
        }
      } catch (const std::exception& ex) {
        writer_error = ex.what();
        exo::rt::Service::request_stop();
      }
    });

    // Joins the writer on any early exit (an exception), before the pipes and the file go away.
    struct JoinOnExit {
      std::atomic<bool>& stop;
      std::thread& thread;
      ~JoinOnExit() {
        stop.store(true, std::memory_order_release);
        if (thread.joinable()) thread.join();
      }
    } join_on_exit{writer_stop, writer};

    exo::rt::log_info("{}: recording {} topics to {} (flush every {} ms, {} samples per ring), {}",
                      svc.name(), topics.size(), ro.out, ro.flush_ms, ro.ring_samples,
                      ro.duration_s > 0
                          ? "for " + (std::ostringstream() << ro.duration_s).str() + " s"
                          : std::string("until SIGTERM/SIGINT"));
    if (!svc.wait_until_ready() && !exo::rt::Service::stop_requested()) exit_code = 3;

    const int64_t start_ns = exo::rt::mono_ns();
    const int64_t end_ns =
        ro.duration_s > 0 ? start_ns + static_cast<int64_t>(ro.duration_s * 1e9) : INT64_MAX;
    std::vector<int32_t> matched(pipes.size(), 0);
    int64_t next_detail = start_ns;
    while (exit_code == 0 && !exo::rt::Service::stop_requested() && exo::rt::mono_ns() < end_ns) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      for (size_t i = 0; i < pipes.size(); ++i) {
        const int32_t m = pipes[i]->matched_writers();
        if (m != matched[i])
          exo::rt::log_info("{}: {}: {} writer{} matched", svc.name(), topics[i].topic, m,
                            m == 1 ? "" : "s");
        matched[i] = m;
      }
      if (exo::rt::mono_ns() >= next_detail) {
        uint64_t overflows = 0;
        for (const auto& p : pipes) overflows += p->overflows();
        svc.set_detail("recording " + ro.out + ": " + std::to_string(rows_written.load()) +
                       " rows, " + std::to_string(overflows) + " ring overflows");
        next_detail += 1'000'000'000;
      }
    }

    // Stop the callbacks, then let the writer drain what is left and flush.
    for (auto& p : pipes) p->stop();
    writer_stop.store(true, std::memory_order_release);
    writer.join();
    const int64_t stop_mono = exo::rt::mono_ns();

    exo::recording::Summary summary;
    summary.stop_realtime_ns = exo::rt::realtime_ns();
    summary.stop_mono_ns = stop_mono;
    nlohmann::json per_topic = nlohmann::json::object();
    uint64_t received_total = 0, overflow_total = 0;
    for (size_t i = 0; i < pipes.size(); ++i) {
      const TopicPipe& p = *pipes[i];
      summary.topics.push_back({p.received(), p.sequence_gaps(), p.overflows()});
      per_topic[topics[i].topic] = {{"type", topics[i].type_name},
                                    {"received", p.received()},
                                    {"rows", rec.rows(i)},
                                    {"sequence_gaps", p.sequence_gaps()},
                                    {"ring_overflows", p.overflows()}};
      received_total += p.received();
      overflow_total += p.overflows();
    }
    nlohmann::json writers = nlohmann::json::array();
    for (const auto& [name, peer] : svc.peers()) {
      if (name == svc.name()) continue;  // its own heartbeats
      summary.writers.push_back(
          {name, peer.host, peer.vendor, peer.pid, peer.lifecycle, peer.last_seen_mono_ns});
      writers.push_back(
          {{"name", name}, {"host", peer.host}, {"vendor", peer.vendor}, {"pid", peer.pid}});
    }
    const uint64_t flushes = rec.flushes();
    const double flush_max_ms = static_cast<double>(rec.max_flush_ns()) * 1e-6;
    uint64_t rows_total = 0;
    for (size_t i = 0; i < pipes.size(); ++i) rows_total += rec.rows(i);
    if (writer_error.empty()) {
      rec.finish(summary);
    } else {
      exo::rt::log_error("{}: writing {} failed: {}", svc.name(), ro.out, writer_error);
      exit_code = 1;
    }
    const double seconds = static_cast<double>(stop_mono - info.start_mono_ns) * 1e-9;
    const uint64_t bytes = file_bytes(ro.out);
    exo::rt::log_info(
        "{}: {} rows in {:.1f} s ({:.0f} rows/s), {} ring overflows, {} flushes (max {:.2f} ms), "
        "{:.2f} MB, {}",
        svc.name(), rows_total, seconds,
        seconds > 0 ? static_cast<double>(rows_total) / seconds : 0.0, overflow_total, flushes,
        flush_max_ms, static_cast<double>(bytes) * 1e-6, ro.out);
    if (overflow_total > 0)
      exo::rt::log_warn(
          "{}: {} samples dropped because the writer thread fell behind (--ring-size)", svc.name(),
          overflow_total);
    svc.write_stats({{"out", ro.out},
                     {"clean_shutdown", writer_error.empty()},
                     {"topics", per_topic},
                     {"received_total", received_total},
                     {"rows_total", rows_total},
                     {"rows_per_s", seconds > 0 ? static_cast<double>(rows_total) / seconds : 0.0},
                     {"ring_overflows_total", overflow_total},
                     {"flushes", flushes},
                     {"flush_max_ms", flush_max_ms},
                     {"file_bytes", bytes},
                     {"recording_s", seconds},
                     {"writers", writers}});
    return exit_code;
  } catch (const std::exception& ex) {
    exo::rt::log_error("{}", ex.what());
    return 1;
  }
}
