# Tests of trocar::plant. Orocos KDL is used here only, as an independent oracle for the
# rigid-body dynamics.
find_package(orocos_kdl REQUIRED)
# 4 s in a Release build; the whole arm's energy and coupling cases (11 bodies, 50 µs steps) take
# minutes under ASan, hence the long timeout (it bounds a hang, not the expected time).
trocar_add_gtest(plant_tests
  SOURCES rigid_body_model_test.cpp plant_test.cpp config_test.cpp model_adapter_test.cpp
          tool_tip_test.cpp
  DEPS trocar::plant trocar::test_alloc ${orocos_kdl_LIBRARIES}
  TIMEOUT 900)
target_include_directories(plant_tests SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS})
target_compile_definitions(plant_tests PRIVATE
  TROCAR_PLANT_CONFIG_DIR="${PROJECT_SOURCE_DIR}/sim/plant/config")
