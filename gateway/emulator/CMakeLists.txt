# exo-device-emulator: the board (gateway/PROTOCOL.md) behind a pty, around the simulated plant.
add_executable(exo-device-emulator main.cpp)
target_link_libraries(exo-device-emulator PRIVATE exo_link_protocol exo_sim_model exo_runtime exo_warnings util)
