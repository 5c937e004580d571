# The daemon's configuration: the strict loader, every section read by its component, the
# backend registry.
trocar_add_gtest(app_config_test
  SOURCES daemon_config_test.cpp
  DEPS trocar::app)
target_compile_definitions(app_config_test PRIVATE
  TROCAR_PLANT_CONFIG_PATH="${PROJECT_SOURCE_DIR}/sim/plant/config/laparoscopic_arm.yaml"
  TROCAR_CANOPEN_EXAMPLE_PATH="${PROJECT_SOURCE_DIR}/drivers/canopen/config/trocard-can0.example.yaml"
  TROCAR_CANOPEN_CONFIG_DIR="${PROJECT_SOURCE_DIR}/drivers/canopen/config")
