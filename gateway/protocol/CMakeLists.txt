# exo_link_protocol: the framed serial protocol between the low-level board and the gateway
# (gateway/PROTOCOL.md). Pure: no DDS, no allocation, no exceptions. Needs only exo_warnings, so
# tests/fuzz can build it in its own (clang) project.
add_library(exo_link_protocol STATIC src/link_protocol.cpp)
target_include_directories(exo_link_protocol PUBLIC include)
target_compile_features(exo_link_protocol PUBLIC cxx_std_20)
target_link_libraries(exo_link_protocol PRIVATE exo_warnings)
