# recorder: records a run's topics to HDF5. A thin process (DDS readers, rings, writer thread)
# around exo_recording (lib/: the HDF5 file writer and the ring, no DDS).
add_subdirectory(lib)

add_executable(recorder main.cpp)
target_link_libraries(recorder PRIVATE exo_recording exo_runtime exo_warnings)
