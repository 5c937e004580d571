# HAL backend `sim`: the plant of trocar::plant stepped in-process (the embedded default).
trocar_add_library(sim_bus SOURCES src/sim_bus.cpp src/config_reader.cpp
  PUBLIC_DEPS trocar::hal trocar::plant trocar::config
  PRIVATE_DEPS trocar::base)
