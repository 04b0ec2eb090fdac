# Header-only helpers shared by the pure libraries (no DDS).
add_library(exo_common INTERFACE)
target_include_directories(exo_common INTERFACE include)
