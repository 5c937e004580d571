# trocard's ROS 2 / CRTK profile: ROS 2's topic and type names (rmw_cyclonedds), its default QoS
# and the CRTK operating states, on the DDS bridge's participant, without linking ROS 2. Pure
# mappings (ros2_mapping) and the profile's readers and writers (Ros2Profile); the bridge routes
# what comes in through the native paths.
find_package(spdlog REQUIRED)
trocar_add_library(ros2
  SOURCES src/ros2_config.cpp src/ros2_mapping.cpp src/ros2_profile.cpp
  PUBLIC_DEPS trocar::dds trocar::ros2_idl trocar::runtime trocar::config
  PRIVATE_DEPS spdlog::spdlog trocar::text
)
