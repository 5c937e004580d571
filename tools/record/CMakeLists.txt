# MCAP recording: trocar::mcap (the MCAP records, a chunked zstd writer with summary and index,
# a scanner and the recovery of a cut file; written from the spec at mcap.dev), trocar::record
# (the DDS recorder: raw CDR samples of trocard's topics through a bounded queue to a writer
# thread) and trocar-record.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

trocar_add_library(mcap
  SOURCES src/records.cpp src/writer.cpp src/reader.cpp
  PRIVATE_DEPS PkgConfig::ZSTD)

trocar_add_library(record
  SOURCES src/recorder.cpp src/schemas.cpp
  PUBLIC_DEPS trocar::mcap trocar::dds
  PRIVATE_DEPS trocar::ros2_idl Threads::Threads)
# idl/trocar.idl is embedded whole: it is the omgidl schema of every native channel.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/idl/trocar.idl)
file(READ ${PROJECT_SOURCE_DIR}/idl/trocar.idl TROCAR_IDL_TEXT)
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/trocar_idl_text.inc @ONLY CONTENT
  "// Generated from idl/trocar.idl by tools/record/CMakeLists.txt.\nstatic constexpr const char* kTrocarIdlText = R\"trocaridl(@TROCAR_IDL_TEXT@)trocaridl\";\n")
target_include_directories(trocar_record PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_compile_definitions(trocar_record PRIVATE TROCAR_VERSION="${PROJECT_VERSION}")

trocar_add_executable(trocar-record SOURCES src/main.cpp DEPS trocar::record CLI11::CLI11)
