# exo_emg: EMG processing chain and human knee torque / stiffness estimate (pure C++, no I/O).
add_library(exo_emg STATIC
  src/butterworth.cpp
  src/estimator.cpp
  src/config.cpp)
target_include_directories(exo_emg PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(exo_emg PUBLIC cxx_std_20)
target_link_libraries(exo_emg PRIVATE exo_warnings exo_common)
