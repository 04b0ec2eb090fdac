# exo_control: fixed-parameter admittance (Chen eq. 21) and joint position loop (pure C++, no I/O).
add_library(exo_control STATIC
  src/controller.cpp
  src/config.cpp)
target_include_directories(exo_control PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(exo_control PUBLIC cxx_std_20)
target_link_libraries(exo_control PRIVATE exo_warnings exo_common Eigen3::Eigen)
