#include "exo/runtime/log.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>

namespace exo::rt {

void init_logging(const std::string& service_name) {
  auto logger = spdlog::stderr_color_mt(service_name);
  logger->set_pattern("%H:%M:%S.%e %n %^%l%$: %v");
  spdlog::set_default_logger(logger);
}

}  // namespace exo::rt
