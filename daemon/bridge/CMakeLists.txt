# trocard's DDS front end: a runtime::ServiceClient on the service thread that bridges
# trocar::dds (topics, QoS, validated conversions) and the control loop's non-RT API.
find_package(spdlog REQUIRED)
trocar_add_library(bridge
  SOURCES src/dds_bridge.cpp src/dds_config.cpp src/stream_port.cpp src/daemon_info.cpp
  PUBLIC_DEPS trocar::dds trocar::runtime trocar::config trocar::ros2
  PRIVATE_DEPS spdlog::spdlog)
