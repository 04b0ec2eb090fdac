// exo-device-emulator: the exoskeleton's STM32 board emulated behind a pseudo-terminal, so the
// gateway (exo-gateway) runs against the simulator's plant exactly as against the hardware.
// It speaks the board side of gateway/PROTOCOL.md: every 1 ms (absolute clock_nanosleep) it
// applies the newest valid command, steps exo::sim::Plant and writes a Sensor frame; a
// BoardStatus frame at 10 Hz; and its own command watchdog (torque off without a valid command
// for --watchdog-ms). When the host closes the device it turns the torque off and logs it.
// Fault injection for the tests: garbage between frames, corrupted CRCs, truncated frames.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <array>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <random>
#include <string>

#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include "exo/gateway/link_protocol.hpp"
#include "exo/sim/plant.hpp"

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void log(const char* fmt, auto... args) {
  std::fprintf(stderr, "exo-device-emulator: ");
  std::fprintf(stderr, fmt, args...);
  std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"exo-device-emulator: the exoskeleton board (link protocol v1) behind a pty, around the simulated plant"};
  std::string pty_link, stats_out;
  double watchdog_ms = 5.0, duration_s = 0.0, speed_kmh = 1.0, torque_limit_nm = 150.0;
  int garbage_every_ms = 0, corrupt_every = 0, truncate_every = 0;
  uint64_t seed = 1;
  bool exit_on_close = false, check_only = false;
  app.add_option("--pty-link", pty_link, "symlink to the pty's slave device (the path the gateway opens)")->required();
  app.add_option("--watchdog-ms", watchdog_ms, "board watchdog: torque off without a valid command this long")->check(CLI::Range(1.0, 1000.0));
  app.add_option("--duration", duration_s, "seconds to run; 0 = until SIGINT/SIGTERM");
  app.add_option("--speed-kmh", speed_kmh, "wearer's gait speed")->check(CLI::Range(0.1, 6.0));
  app.add_option("--seed", seed, "EMG synthesis seed");
  app.add_option("--torque-limit-nm", torque_limit_nm, "commands above this |torque| are rejected");
  app.add_option("--inject-garbage-every-ms", garbage_every_ms, "write 1..40 random bytes between frames every N ms")->check(CLI::NonNegativeNumber);
  app.add_option("--corrupt-crc-every", corrupt_every, "flip a byte in every Nth sensor frame")->check(CLI::NonNegativeNumber);
  app.add_option("--truncate-every", truncate_every, "send only the first half of every Nth sensor frame")->check(CLI::NonNegativeNumber);
  app.add_option("--stats-out", stats_out, "JSON statistics written at exit");
  app.add_flag("--exit-on-close", exit_on_close, "exit once the host has closed the device");
  app.add_flag("--check-config", check_only, "check the options and exit");
  CLI11_PARSE(app, argc, argv);
  if (check_only) return 0;

  exo::sim::PlantParams params;
  params.gait.speed_kmh = speed_kmh;
  params.emg.seed = seed;
  const exo::sim::Plant plant(params);
  exo::sim::PlantState state = plant.initial_state();

  int master = -1, slave = -1;
  char name[128] = {};
  if (openpty(&master, &slave, name, nullptr, nullptr) != 0) {
    log("openpty: %s", std::strerror(errno));
    return 1;
  }
  termios t{};
  tcgetattr(slave, &t);
  cfmakeraw(&t);
  cfsetispeed(&t, B2000000);
  cfsetospeed(&t, B2000000);
  tcsetattr(slave, TCSANOW, &t);
  // The board does not hold the host's end: closing our slave fd lets POLLHUP on the master say
  // whether a host has the device open.
  close(slave);
  fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
  unlink(pty_link.c_str());
  if (symlink(name, pty_link.c_str()) != 0) {
    log("symlink %s -> %s: %s", pty_link.c_str(), name, std::strerror(errno));
    return 1;
  }
  log("board on %s (link %s), watchdog %.1f ms", name, pty_link.c_str(), watchdog_ms);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::signal(SIGPIPE, SIG_IGN);

  using namespace exo::link;
  const Scales scales;
  Parser parser;
  Frame scratch{};
  std::mt19937_64 rng(seed * 7919 + 13);
  const int64_t watchdog_ns = static_cast<int64_t>(watchdog_ms * 1e6);
  std::array<int64_t, 256> sample_ns{};  // sampling time of sensor frame seq % 256

  // Board state.
  bool connected = false, have_command = false, soft_estop = false, rejected = false;
  uint32_t pending_cmd_seq = 0, applied_cmd_seq = 0, sensor_seq = 0, status_seq = 0;
  CommandFrame pending{}, applied{};
  bool pending_new = false;
  int64_t last_valid_ns = 0, applied_at_ns = 0;
  bool watchdog_tripped = true, prev_motor_on = false;
  uint64_t ticks = 0, commands_ok = 0, commands_invalid = 0, watchdog_trips = 0, host_opens = 0,
           host_closes = 0, frames_written = 0, write_short = 0, crc_corrupted = 0, truncated = 0,
           garbage_bursts = 0, garbage_bytes = 0, frames_damaged = 0, torque_off_on_close = 0;
  uint64_t last_wd_trip_tick = 0;

  const int64_t start = now_ns();
  const int64_t end = duration_s > 0 ? start + static_cast<int64_t>(duration_s * 1e9) : INT64_MAX;
  int64_t next = start;
  int64_t next_garbage = garbage_every_ms > 0 ? start + garbage_every_ms * 1'000'000LL : INT64_MAX;

  auto write_all = [&](const uint8_t* p, size_t n) {
    if (!connected) return;
    const ssize_t w = write(master, p, n);
    if (w != static_cast<ssize_t>(n)) ++write_short;
  };

  while (!g_stop.load()) {
    next += 1'000'000;
    timespec ts{static_cast<time_t>(next / 1'000'000'000), static_cast<long>(next % 1'000'000'000)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR && !g_stop.load()) {}
    const int64_t now = now_ns();
    if (now > end) break;
    if (now - next > 50'000'000) next = now;  // after a stall, do not burst
    ++ticks;

    // Is a host holding the device open? (POLLHUP on the master = no slave fd open.)
    pollfd p{master, POLLIN, 0};
    poll(&p, 1, 0);
    const bool open_now = !(p.revents & POLLHUP);
    if (open_now && !connected) {
      ++host_opens;
      log("host opened the device");
      parser.reset();
    } else if (!open_now && connected) {
      ++host_closes;
      if (prev_motor_on || have_command) ++torque_off_on_close;
      log("host closed the device: torque off (motor off, backdrivable)");
      have_command = false;
      pending_new = false;
    }
    connected = open_now;

    // Commands received since the last tick: the newest valid one is applied.
    if (connected) {
      uint8_t buf[1024];
      for (;;) {
        const ssize_t n = read(master, buf, sizeof buf);
        if (n <= 0) break;  // EAGAIN, or EIO once the host has gone (caught by POLLHUP above)
        parser.consume(buf, static_cast<size_t>(n), scratch, [&](const Frame& f) noexcept {
          if (f.type != FrameType::Command) return;
          const CommandFrame& c = f.command;
          const uint32_t age = sensor_seq - c.answers_sensor_seq;  // sensor frames since the answered one
          const bool valid = (c.motor_mode == kMotorModeOff || c.motor_mode == kMotorModeTorque) &&
                             (c.flags & ~kCommandKnownMask) == 0 &&
                             std::abs(static_cast<double>(c.torque_ref_mnm)) <= torque_limit_nm * 1e3 &&
                             sensor_seq > 0 && age <= static_cast<uint32_t>(watchdog_ns / 1'000'000);
          if (!valid) {
            ++commands_invalid;
            rejected = true;
            return;
          }
          rejected = false;
          ++commands_ok;
          pending = c;
          pending_cmd_seq = f.seq;
          pending_new = true;
          last_valid_ns = now;
        });
      }
    }
    if (pending_new) {
      applied = pending;
      applied_cmd_seq = pending_cmd_seq;
      applied_at_ns = now;
      have_command = true;
      pending_new = false;
      if (applied.flags & kCommandSoftEStop) soft_estop = true;
      if (applied.flags & kCommandClearFaults) soft_estop = false;
    }
    const bool wd = !have_command || now - last_valid_ns > watchdog_ns;
    if (wd && !watchdog_tripped) {
      ++watchdog_trips;
      last_wd_trip_tick = ticks;
      if (connected) log("watchdog: no valid command for %.1f ms: torque off", watchdog_ms);
    }
    watchdog_tripped = wd;
    const bool motor_on = !wd && !soft_estop && applied.motor_mode == kMotorModeTorque;
    prev_motor_on = motor_on;

    const exo::sim::PlantInput in{motor_on ? exo::sim::MotorMode::Torque : exo::sim::MotorMode::Off,
                                  motor_on ? static_cast<double>(applied.torque_ref_mnm) * 1e-3 : 0.0};
    const exo::sim::PlantOutput o = plant.step(in, state);

    SensorSample s;
    // The board's timer: 1000 us per tick, the plant's own time (after a host stall the ticks that
    // catch up are still 1 ms of plant time apart, and so are their time stamps).
    s.board_time_us = static_cast<uint32_t>(std::llround(o.time_s * 1e6));
    s.knee_angle_rad = o.knee_angle_rad;
    s.gear_angle_rad = 0.0;
    s.motor_angle_rad = o.motor_angle_rad;
    s.motor_velocity_rad_s = o.motor_velocity_rad_s;
    s.spring_deflection_rad = o.spring_deflection_rad;
    s.stiffness_motor_angle_rad = 0.0;
    s.plate_displacement_m = 0.0;
    for (size_t i = 0; i < 4; ++i) s.emg_mv[i] = static_cast<double>(o.emg_raw_mv[i]);
    s.status = static_cast<uint16_t>((motor_on ? 0 : kStatusMotorTorqueOff) |
                                     (wd ? kStatusWatchdogTripped : 0) |
                                     (soft_estop ? kStatusEStopPressed : 0) |
                                     (rejected ? kStatusCommandRejected : 0));
    s.last_command_seq = have_command ? applied_cmd_seq : 0;
    s.command_latency_s = have_command ? static_cast<double>(applied_at_ns - sample_ns[applied.answers_sensor_seq % 256]) * 1e-9 : 0.0;
    SensorFrame wire{};
    sensor_to_wire(s, scales, wire);
    uint8_t frame[kMaxFrameSize];
    const uint32_t seq = sensor_seq++;
    sample_ns[seq % 256] = now;
    size_t n = encode_sensor(wire, seq, frame, sizeof frame);
    bool damaged = false;
    if (corrupt_every > 0 && seq % static_cast<uint32_t>(corrupt_every) == static_cast<uint32_t>(corrupt_every) - 1) {
      frame[kHeaderSize + rng() % kSensorPayloadSize] ^= static_cast<uint8_t>(1 + rng() % 255);
      if (connected) ++crc_corrupted;
      damaged = true;
    }
    if (truncate_every > 0 && seq % static_cast<uint32_t>(truncate_every) == static_cast<uint32_t>(truncate_every) - 1) {
      n /= 2;
      if (connected) ++truncated;
      damaged = true;
    }
    if (damaged && connected) ++frames_damaged;  // sent corrupted and/or truncated
    write_all(frame, n);
    ++frames_written;

    if (ticks % 100 == 1) {
      BoardStatusFrame b{};
      b.uptime_ms = static_cast<uint32_t>((now - start) / 1'000'000);
      b.board_time_us = s.board_time_us;  // the sensor frames' clock
      b.firmware_version = 0x0100;
      b.watchdog_timeout_us = static_cast<uint16_t>(std::min(65535.0, watchdog_ms * 1000.0));
      const ParserStats& ps = parser.stats();
      b.rx_frames_ok = static_cast<uint32_t>(ps.frames_ok);
      b.rx_crc_errors = static_cast<uint32_t>(ps.crc_errors);
      b.rx_framing_errors = static_cast<uint32_t>(ps.header_errors + ps.length_errors);
      b.rx_bytes_discarded = static_cast<uint32_t>(ps.bytes_discarded);
      b.status = s.status;
      write_all(frame, encode_board_status(b, status_seq++, frame, sizeof frame));
    }
    if (now >= next_garbage) {
      next_garbage += garbage_every_ms * 1'000'000LL;
      uint8_t g[40];
      const size_t len = 1 + rng() % sizeof g;
      for (size_t i = 0; i < len; ++i) g[i] = static_cast<uint8_t>(rng());
      if (len >= 2 && rng() % 4 == 0) { g[0] = kSync0; g[1] = kSync1; }  // a false sync now and then
      write_all(g, len);
      if (connected) {
        ++garbage_bursts;
        garbage_bytes += len;
      }
    }
    if (exit_on_close && host_closes > 0) break;
  }
  (void)last_wd_trip_tick;
  log("stopping after %llu ticks: %llu commands ok, %llu invalid, %llu watchdog trips, host opened %llu closed %llu times",
      static_cast<unsigned long long>(ticks), static_cast<unsigned long long>(commands_ok),
      static_cast<unsigned long long>(commands_invalid), static_cast<unsigned long long>(watchdog_trips),
      static_cast<unsigned long long>(host_opens), static_cast<unsigned long long>(host_closes));
  unlink(pty_link.c_str());
  close(master);
  if (!stats_out.empty()) {
    const ParserStats& ps = parser.stats();
    nlohmann::json j = {{"ticks", ticks}, {"sensor_frames", frames_written}, {"commands_ok", commands_ok},
                        {"commands_invalid", commands_invalid}, {"watchdog_trips", watchdog_trips},
                        {"host_opens", host_opens}, {"host_closes", host_closes},
                        {"torque_off_on_close", torque_off_on_close},
                        {"motor_on_at_exit", prev_motor_on},
                        {"short_writes", write_short}, {"crc_corrupted", crc_corrupted},
                        {"truncated", truncated}, {"frames_damaged", frames_damaged}, {"garbage_bursts", garbage_bursts},
                        {"garbage_bytes", garbage_bytes},
                        {"rx", {{"frames_ok", ps.frames_ok}, {"crc_errors", ps.crc_errors},
                                {"bytes_discarded", ps.bytes_discarded}}}};
    std::ofstream(stats_out) << j.dump(2) << "\n";
  }
  return 0;
}
