// Per-cycle compute of every 1 kHz step, and what the runtime adds around it.
//   build/bin/exo-bench-cycle [--benchmark_repetitions=5]
#include <benchmark/benchmark.h>
#include <dds/ddsi/ddsi_cdrstream.h>

#include <cmath>

#include "exo/control/controller.hpp"
#include "exo/device/watchdog.hpp"
#include "exo/emg/emg.hpp"
#include "exo/runtime/cycle_monitor.hpp"
#include "exo/runtime/latest.hpp"
#include "exo/runtime/messages.hpp"
#include "exo/safety/supervisor.hpp"
#include "exo/sim/plant.hpp"

namespace {

void BM_PlantStep(benchmark::State& st) {
  const exo::sim::Plant plant(exo::sim::PlantParams{});
  auto s = plant.initial_state();
  const exo::sim::PlantInput in{exo::sim::MotorMode::Torque, 2.0};
  for (auto _ : st) benchmark::DoNotOptimize(plant.step(in, s));
}
BENCHMARK(BM_PlantStep);

void BM_EmgEstimatorStep(benchmark::State& st) {
  auto p = *exo::emg::default_params("chen");
  p.calibrated = true;
  const exo::emg::Estimator est(p);
  auto s = est.initial_state();
  exo::emg::EmgInput in;
  float x = 0.1f;
  for (auto _ : st) {
    x = -x;
    in.raw_mv = {x, 0.5f * x, -x, 0.2f};
    benchmark::DoNotOptimize(est.step(in, s));
  }
}
BENCHMARK(BM_EmgEstimatorStep);

void BM_ControllerAdmittanceStep(benchmark::State& st) {
  exo::control::ControllerParams p;
  const exo::control::Controller c(p);
  auto s = c.initial_state();
  exo::control::ControllerInput in{exo::control::Mode::Admittance, 3.0, true, 0.5, 0.1};
  for (auto _ : st) benchmark::DoNotOptimize(c.step(in, s));
}
BENCHMARK(BM_ControllerAdmittanceStep);

void BM_SupervisorTick(benchmark::State& st) {
  std::vector<std::string> errors;
  auto policy = exo::safety::Policy::load_yaml(EXO_SOURCE_DIR "/deploy/safety-policy.yaml", errors);
  exo::safety::Supervisor sup(*policy);
  int64_t now = 1'000'000'000;
  sup.start(now);
  uint64_t seq = 0;
  for (auto _ : st) {
    now += 1'000'000;
    ++seq;
    for (int i = 0; i < sup.stream_count(); ++i) sup.on_sample(i, now, seq);
    for (int i = 0; i < sup.service_count(); ++i) sup.on_heartbeat(i, now, 2);
    sup.check_joint_state({0.5, 0.1, 3.0}, now);
    sup.check_estimate(0, now);
    sup.check_command(2.0, true, now);
    sup.tick(now);
    exo::safety::Event e;
    while (sup.pop_event(e)) benchmark::DoNotOptimize(e);
  }
}
BENCHMARK(BM_SupervisorTick);

void BM_DeviceWatchdog(benchmark::State& st) {
  exo::device::WatchdogParams p;
  exo::device::WatchdogInput in;
  in.have_command = in.have_safety_state = true;
  in.motor_mode = 1;
  in.torque_ref_nm = 3.0;
  for (auto _ : st) {
    in.now_ns += 1'000'000;
    in.command_arrival_ns = in.safety_arrival_ns = in.now_ns - 200'000;
    benchmark::DoNotOptimize(exo::device::evaluate(p, in));
  }
}
BENCHMARK(BM_DeviceWatchdog);

void BM_LatestStoreLoad_JointState(benchmark::State& st) {
  exo::rt::Latest<exo_JointState> slot;
  exo_JointState j{}, out{};
  for (auto _ : st) {
    ++j.source_seq;
    slot.store(j);
    slot.load(out);
    benchmark::DoNotOptimize(out);
  }
}
BENCHMARK(BM_LatestStoreLoad_JointState);

void BM_CycleMonitorArrival(benchmark::State& st) {
  exo::rt::CycleMonitor m;
  m.configure(1'000'000, 2'000'000);
  int64_t t = 0;
  uint64_t seq = 0;
  for (auto _ : st) m.on_arrival(t += 1'000'000, ++seq);
}
BENCHMARK(BM_CycleMonitorArrival);

// The encoding both vendors' paths use for a JointState (Cyclone's CDR stream over the idlc ops).
void BM_CdrEncodeJointState(benchmark::State& st) {
  exo_JointState j{};
  j.knee_angle_rad = 0.5;
  unsigned char buf[512];
  for (auto _ : st) {
    dds_ostreamLE_t os{};
    os.x.m_buffer = buf;
    os.x.m_size = sizeof buf;
    os.x.m_xcdr_version = 1;
    dds_stream_writeLE(&os, reinterpret_cast<const char*>(&j), exo_JointState_desc.m_ops);
    benchmark::DoNotOptimize(os.x.m_index);
  }
}
BENCHMARK(BM_CdrEncodeJointState);

}  // namespace

BENCHMARK_MAIN();
