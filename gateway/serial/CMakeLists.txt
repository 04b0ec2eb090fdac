# exo_serial_link: the host end of the board link over a serial port (termios + parser glue);
# exo-gateway: the device node over it (the board is the loop's clock).
add_library(exo_serial_link STATIC src/serial_link.cpp)
target_include_directories(exo_serial_link PUBLIC include)
target_link_libraries(exo_serial_link PUBLIC exo_link_protocol PRIVATE exo_warnings)

add_executable(exo-gateway main.cpp)
target_link_libraries(exo-gateway PRIVATE exo_serial_link exo_device_node exo_runtime exo_common exo_warnings)
