# One definition of every message (exo.idl), two generators.
#
# The stack's own code uses the idlc C types everywhere: they are plain, trivially copyable structs
# (all members fixed-size), so the 1 kHz path copies them without allocating. Cyclone carries them
# natively. Fast DDS carries the same structs through one generic TopicDataType (services/runtime)
# that encodes them with Cyclone's CDR stream routines driven by the idlc type descriptor, so
# there is no hand-written converter and no second definition. The fastddsgen classes are built
# too: the wire test serialises the same values with Fast DDS's own generated code and proves the
# two vendors put the same bytes on the wire.
idlc_generate(TARGET exo_idl_c FILES ${CMAKE_CURRENT_SOURCE_DIR}/exo.idl)
target_include_directories(exo_idl_c INTERFACE ${CMAKE_CURRENT_BINARY_DIR})

find_program(FASTDDSGEN fastddsgen REQUIRED)
set(fastdds_out ${CMAKE_CURRENT_BINARY_DIR}/fastdds)
set(fastdds_sources ${fastdds_out}/exo.cxx ${fastdds_out}/exoPubSubTypes.cxx)
add_custom_command(
  OUTPUT ${fastdds_sources} ${fastdds_out}/exo.h ${fastdds_out}/exoPubSubTypes.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${fastdds_out}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/fastdds_tmp
  # No -typeros2 (renames the type), no -typeobject (Cyclone drops endpoints announcing it).
  COMMAND ${CMAKE_COMMAND} -E env JAVA_TOOL_OPTIONS=-XX:-UsePerfData
          ${FASTDDSGEN} -replace -d ${fastdds_out} -t ${CMAKE_CURRENT_BINARY_DIR}/fastdds_tmp
          ${CMAKE_CURRENT_SOURCE_DIR}/exo.idl
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/exo.idl
  COMMENT "fastddsgen exo.idl"
  VERBATIM)
add_library(exo_idl_fastdds STATIC ${fastdds_sources})
# Included as "fastdds/exo.h" so that it never shadows idlc's "exo.h".
target_include_directories(exo_idl_fastdds PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(exo_idl_fastdds PUBLIC fastrtps fastcdr)
set_target_properties(exo_idl_fastdds PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The C types compiled once into one library (idlc_generate gives an INTERFACE target whose
# sources would otherwise be compiled into every consumer).
add_library(exo_messages STATIC)
target_link_libraries(exo_messages PRIVATE exo_idl_c PUBLIC CycloneDDS::ddsc)
target_include_directories(exo_messages PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
set_target_properties(exo_messages PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The HDF5 compound type of every message, for the recorder (services/recorder): generated from
# the same IDL by gen_hdf5_types.py, built with HOFFSET on the idlc structs above, so a recording's
# tables can never disagree with the messages (tests/unit/recorder checks sizes and offsets).
find_package(HDF5 REQUIRED COMPONENTS C)
find_program(EXO_IDL_PYTHON NAMES python3 HINTS /usr/bin REQUIRED)
set(hdf5_types_out ${CMAKE_CURRENT_BINARY_DIR}/hdf5)
add_custom_command(
  OUTPUT ${hdf5_types_out}/exo_hdf5_types.hpp ${hdf5_types_out}/exo_hdf5_types.cpp
  COMMAND ${CMAKE_COMMAND} -E make_directory ${hdf5_types_out}
  COMMAND ${EXO_IDL_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/gen_hdf5_types.py ${CMAKE_CURRENT_SOURCE_DIR}/exo.idl
          ${hdf5_types_out}/exo_hdf5_types.hpp ${hdf5_types_out}/exo_hdf5_types.cpp
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/exo.idl ${CMAKE_CURRENT_SOURCE_DIR}/gen_hdf5_types.py
  COMMENT "gen_hdf5_types.py exo.idl"
  VERBATIM)
add_library(exo_hdf5_types STATIC ${hdf5_types_out}/exo_hdf5_types.cpp)
target_include_directories(exo_hdf5_types PUBLIC ${hdf5_types_out})
target_link_libraries(exo_hdf5_types PUBLIC exo_messages hdf5::hdf5 PRIVATE exo_warnings)
target_compile_features(exo_hdf5_types PUBLIC cxx_std_20)
