# The ROS 2 / CRTK profile: its mappings (pure), its config in the daemon's loader, and the
# bridge with the profile on beside the real loop in simulated time (the RT tick unchanged).
trocar_add_gtest(ros2_test
  SOURCES ros2_mapping_test.cpp ros2_config_test.cpp
  DEPS trocar::ros2 trocar::app
  TIMEOUT 60)
