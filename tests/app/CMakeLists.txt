# The daemon's configuration: the strict loader, every section read by its component, the
# backend registry.
trocar_add_gtest(app_config_test
  SOURCES daemon_config_test.cpp
  DEPS trocar::app)
