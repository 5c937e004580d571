# CANopen CiA 301 master and CiA 402 drive profile; HAL backend `canopen`.
trocar_add_library(canopen
  SOURCES src/codec.cpp src/cia402.cpp src/drive_pdo.cpp src/sdo_client.cpp src/canopen_bus.cpp
          src/bus_load.cpp src/config_reader.cpp src/fd_pdo.cpp src/bus_layout.cpp
          src/layout_bus.cpp
  PUBLIC_DEPS trocar::socketcan trocar::hal trocar::config)
# Prints each bus's budget of a config's hal.canopen layout at its period (docs/BENCHMARKS.md).
trocar_add_executable(trocar-can-layout SOURCES src/can_layout_main.cpp DEPS trocar::canopen)
