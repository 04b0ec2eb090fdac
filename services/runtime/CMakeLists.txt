# The runtime every service shares: vendor-neutral DDS, QoS profile, cycle monitor, service frame.
find_package(CLI11 CONFIG QUIET)
find_package(spdlog REQUIRED)

add_library(exo_runtime STATIC
  src/cycle_monitor.cpp
  src/dds.cpp
  src/dds_cyclone.cpp
  src/dds_fastdds.cpp
  src/log.cpp
  src/qos_profile.cpp
  src/service.cpp)
target_include_directories(exo_runtime PUBLIC include)
target_link_libraries(exo_runtime
  PUBLIC exo_messages CycloneDDS::ddsc nlohmann_json::nlohmann_json spdlog::spdlog Threads::Threads
  PRIVATE fastrtps fastcdr yaml-cpp exo_warnings)
