# The ROS 2 / CRTK profile: its mappings (pure), its config in the daemon's loader, and the
# bridge with the profile on beside the real loop in simulated time (the RT tick unchanged).
trocar_add_gtest(ros2_test
  SOURCES ros2_mapping_test.cpp ros2_config_test.cpp
  DEPS trocar::ros2 trocar::app
  TIMEOUT 60)

trocar_add_gtest(ros2_loop_test
  SOURCES ros2_loop_test.cpp
  DEPS trocar::app trocar::bridge trocar::sim_bus trocar::plant trocar::test_alloc
  TIMEOUT 120)
set_tests_properties(ros2_loop_test PROPERTIES
  ENVIRONMENT "CYCLONEDDS_URI=file://${PROJECT_SOURCE_DIR}/tools/config/cyclonedds-loopback.xml")
