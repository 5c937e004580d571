# trocar-ros-tap: the sample file, the type table, and the executable against Cyclone on loopback
# (raw bytes written by the tap read back as the generated C type by this process; samples this
# process writes captured by the tap byte for byte). Domain 220.
if(NOT TARGET trocar-ros-tap)
  return()
endif()
set(TROCAR_ROS_TAP_LOOPBACK_CONFIG ${PROJECT_SOURCE_DIR}/tools/config/cyclonedds-loopback.xml)
trocar_add_gtest(ros_tap_test
  SOURCES sample_file_test.cpp tap_loopback_test.cpp
  DEPS trocar::ros_tap trocar::test_process
  LABELS "dds;ros2"
  TIMEOUT 120)
add_dependencies(ros_tap_test trocar-ros-tap)
target_compile_definitions(ros_tap_test PRIVATE
  TROCAR_ROS_TAP="$<TARGET_FILE:trocar-ros-tap>"
  TROCAR_ROS_TAP_LOOPBACK_CONFIG="${TROCAR_ROS_TAP_LOOPBACK_CONFIG}")
set_tests_properties(ros_tap_test PROPERTIES
  ENVIRONMENT "CYCLONEDDS_URI=file://${TROCAR_ROS_TAP_LOOPBACK_CONFIG}")
