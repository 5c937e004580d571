# The daemon's runtime: configuration of the whole process and the fixed-rate control loop.
find_package(Threads REQUIRED)

# The shipped default config is compiled in, so --print-default-config prints exactly the file.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/config/trocard-sim.yaml TROCAR_DEFAULT_CONFIG)
configure_file(src/default_config.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/default_config.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS config/trocard-sim.yaml)

trocar_add_library(runtime
  SOURCES src/daemon_config.cpp src/control_loop.cpp src/service.cpp ${CMAKE_CURRENT_BINARY_DIR}/default_config.cpp
  PUBLIC_DEPS trocar::control trocar::trajectory trocar::safety trocar::rt trocar::hal
              trocar::sim_bus trocar::canopen Threads::Threads
  PRIVATE_DEPS trocar::config trocar::plant trocar::service trocar::text)
# dds.domain_id is checked against trocar::dds::kMaxDomainId (a header-only constant shared with
# the bridge and trocarctl); the loader needs its header, not Cyclone.
target_include_directories(trocar_runtime PRIVATE ${PROJECT_SOURCE_DIR}/daemon/dds/include)
