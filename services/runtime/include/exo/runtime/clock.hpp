#pragma once

#include <time.h>

#include <cstdint>

namespace exo::rt {

inline int64_t to_ns(const timespec& ts) noexcept {
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000LL + ts.tv_nsec;
}
// CLOCK_MONOTONIC: sensor time stamps and every interval on one host.
inline int64_t mono_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return to_ns(ts);
}
// CLOCK_REALTIME: event times that operators compare across hosts.
inline int64_t realtime_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return to_ns(ts);
}
inline timespec to_timespec(int64_t ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / 1'000'000'000LL);
  ts.tv_nsec = static_cast<long>(ns % 1'000'000'000LL);
  return ts;
}
// Sleeps until an absolute CLOCK_MONOTONIC time.
inline void sleep_until_mono(int64_t ns) noexcept {
  const timespec ts = to_timespec(ns);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) != 0) {
  }
}

}  // namespace exo::rt
