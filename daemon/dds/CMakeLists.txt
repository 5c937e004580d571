# The DDS building blocks: a thin RAII C++ layer over Cyclone DDS's C API, the QoS
# table, validated conversions between the IDL samples (trocar::idl) and the daemon's types, and
# the non-RT publisher of the per-tick streams. Nothing here may run on the RT thread.
find_package(CycloneDDS REQUIRED)
find_package(spdlog REQUIRED)

# The project's loopback Cyclone config is compiled in (trocar/dds/loopback_config.hpp), so an
# empty dds.config never means Cyclone's multicast defaults.
set(TROCAR_LOOPBACK_CONFIG_FILE ${PROJECT_SOURCE_DIR}/tools/config/cyclonedds-loopback.xml)
file(READ ${TROCAR_LOOPBACK_CONFIG_FILE} TROCAR_LOOPBACK_CONFIG)
configure_file(src/loopback_config.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/loopback_config.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${TROCAR_LOOPBACK_CONFIG_FILE})

trocar_add_library(dds
  SOURCES src/entity.cpp src/qos.cpp src/participant.cpp src/waitset.cpp src/convert.cpp
          src/tick_publisher.cpp src/matching.cpp src/liveliness_events.cpp
          src/liveliness_keeper.cpp src/malformed_samples.cpp
          ${CMAKE_CURRENT_BINARY_DIR}/loopback_config.cpp
  PUBLIC_DEPS trocar::idl CycloneDDS::ddsc trocar::trajectory trocar::control trocar::text
              trocar::tick trocar::stream
  PRIVATE_DEPS spdlog::spdlog)
