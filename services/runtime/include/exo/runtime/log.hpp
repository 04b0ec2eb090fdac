// Logging for the slow paths (start-up, shutdown, operator actions). Never call from a 1 kHz path.
#pragma once

#include <spdlog/spdlog.h>

namespace exo::rt {

template <class... Args>
void log_info(spdlog::format_string_t<Args...> fmt, Args&&... args) {
  spdlog::info(fmt, std::forward<Args>(args)...);
}
template <class... Args>
void log_warn(spdlog::format_string_t<Args...> fmt, Args&&... args) {
  spdlog::warn(fmt, std::forward<Args>(args)...);
}
template <class... Args>
void log_error(spdlog::format_string_t<Args...> fmt, Args&&... args) {
  spdlog::error(fmt, std::forward<Args>(args)...);
}
// Logs go to stderr with the service name, so exoctl can interleave them.
void init_logging(const std::string& service_name);

}  // namespace exo::rt
