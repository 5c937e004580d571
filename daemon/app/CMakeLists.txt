# The composition root of trocard: the daemon's whole configuration (each section read by the
# component that uses it), the registry of HAL backends, and the service built from them.

# The shipped default config is compiled in, so --print-default-config prints exactly the file.
# So is the second shipped config, the whole arm (trocard-sim-arm.yaml).
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/config/trocard-sim.yaml TROCAR_DEFAULT_CONFIG)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/config/trocard-sim-arm.yaml TROCAR_SIM_ARM_CONFIG)
configure_file(src/default_config.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/default_config.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS config/trocard-sim.yaml
  config/trocard-sim-arm.yaml)

trocar_add_library(app
  SOURCES src/daemon_config.cpp src/backends.cpp ${CMAKE_CURRENT_BINARY_DIR}/default_config.cpp
  PUBLIC_DEPS trocar::runtime trocar::bridge trocar::sim_bus trocar::canopen trocar::config
    trocar::plant)
# The version trocard reports (DaemonInfo.version), as the recorder does.
target_link_libraries(trocar_app PRIVATE trocar::version)
