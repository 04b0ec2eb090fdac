# exo_recording: the HDF5 file writer of the recorder and its SPSC ring (no DDS).
# The file's attributes name the build: PROJECT_VERSION and the SHA-256 of idl/exo.idl (computed
# at configure time; CMAKE_CONFIGURE_DEPENDS re-runs the configuration when the IDL changes, so
# the hash always matches the types the build generated from it).
set(exo_idl_file ${PROJECT_SOURCE_DIR}/idl/exo.idl)
file(SHA256 ${exo_idl_file} exo_idl_sha256)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${exo_idl_file})

add_library(exo_recording STATIC src/recording.cpp)
target_include_directories(exo_recording PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(exo_recording PUBLIC cxx_std_20)
target_compile_definitions(exo_recording PRIVATE
  EXO_PROJECT_VERSION="${PROJECT_VERSION}"
  EXO_IDL_SHA256="${exo_idl_sha256}")
target_link_libraries(exo_recording PUBLIC exo_hdf5_types Threads::Threads PRIVATE exo_warnings)
