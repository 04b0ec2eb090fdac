# exo_safety: the safety supervisor's pure library (no DDS, no I/O in the tick).
add_library(exo_safety STATIC
  src/supervisor.cpp
  src/policy.cpp
  src/policy_yaml.cpp)
target_include_directories(exo_safety PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(exo_safety PUBLIC cxx_std_20)
# yaml-cpp is used only by the policy loader (src/policy_yaml.cpp); it is not in the public header.
target_link_libraries(exo_safety PRIVATE exo_warnings yaml-cpp)
