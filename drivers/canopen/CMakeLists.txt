# CANopen CiA 301 master and CiA 402 drive profile; HAL backend `canopen`.
trocar_add_library(canopen
  SOURCES src/codec.cpp src/cia402.cpp src/drive_pdo.cpp src/sdo_client.cpp src/canopen_bus.cpp
          src/bus_load.cpp src/config_reader.cpp
  PUBLIC_DEPS trocar::socketcan trocar::hal trocar::config)
