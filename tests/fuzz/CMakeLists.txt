# libFuzzer targets: a project of its own, configured apart from the main build with clang
# (run_fuzz.sh does it: CC=clang CXX=clang++ cmake -S tests/fuzz -B build-fuzz -G Ninja).
# It builds gateway/protocol from source with coverage instrumentation and needs nothing else
# from the tree (no DDS): only clang and its compiler-rt (Debian: clang, libclang-rt-14-dev).
cmake_minimum_required(VERSION 3.22)
project(exo_fuzz LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

option(EXO_FUZZ "Build the libFuzzer targets" ON)
option(EXO_WERROR "Treat warnings as errors" OFF)

if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(WARNING "tests/fuzz: libFuzzer needs clang (CXX=clang++), not ${CMAKE_CXX_COMPILER_ID}; "
                  "nothing to build")
  return()
endif()
if(NOT EXO_FUZZ)
  return()
endif()

# The main tree's warning target (cmake/warnings.cmake), for the libraries added below.
add_library(exo_warnings INTERFACE)
target_compile_options(exo_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
  -Wno-sign-conversion -Wnon-virtual-dtor -Wold-style-cast -Wcast-align)
if(EXO_WERROR)
  target_compile_options(exo_warnings INTERFACE -Werror)
endif()

# Everything compiled here carries coverage instrumentation and the sanitizers; only the fuzz
# executables link libFuzzer's main.
set(EXO_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer)
add_compile_options(-fsanitize=fuzzer-no-link ${EXO_SANITIZERS})

get_filename_component(EXO_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
add_subdirectory(${EXO_ROOT}/gateway/protocol ${CMAKE_CURRENT_BINARY_DIR}/gateway_protocol)

add_executable(link_parser_fuzz link_parser_fuzz.cpp)
target_link_libraries(link_parser_fuzz PRIVATE exo_link_protocol exo_warnings)
target_link_options(link_parser_fuzz PRIVATE -fsanitize=fuzzer ${EXO_SANITIZERS})
