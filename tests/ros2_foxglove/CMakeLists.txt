# trocard's ROS 2 / CRTK profile checked with decoders and encoders that are not ours: the npm
# packages of tools/ros2/node (Foxglove's ROS 2 CDR reader and writer, the ROS 2 message
# definitions of rosmsg-msgs-common, crtk_msgs parsed from tools/ros2/msg) against a real trocard
# (sim, ros2 profile on) through trocar-ros-tap. The npm packages are installed from the lock file
# by the fixture ros2_foxglove.npm_ci, which fails (never skips) when it cannot. Domains 166-167 (integration harness indices 76-77).
if(NOT TARGET trocard OR NOT TARGET trocarctl OR NOT TARGET trocar-ros-tap)
  message(STATUS "tests/ros2_foxglove: trocard, trocarctl or trocar-ros-tap not in this build; skipped")
  return()
endif()
find_program(TROCAR_NPM npm)
find_program(TROCAR_NODE node)
find_package(nlohmann_json REQUIRED)
set(TROCAR_ROS2_NODE_DIR ${CMAKE_CURRENT_BINARY_DIR}/node)
set(TROCAR_ROS2_LOOPBACK ${PROJECT_SOURCE_DIR}/tools/config/cyclonedds-loopback.xml)

add_test(NAME ros2_foxglove.npm_ci
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR}/tools/ros2/node -DDEST=${TROCAR_ROS2_NODE_DIR}
          -DNPM=${TROCAR_NPM} -P ${CMAKE_CURRENT_SOURCE_DIR}/npm_ci.cmake)
set_tests_properties(ros2_foxglove.npm_ci PROPERTIES FIXTURES_SETUP ros2_node LABELS "ros2" TIMEOUT 300)

add_executable(ros2_foxglove_test ros2_foxglove_test.cpp)
target_link_libraries(ros2_foxglove_test PRIVATE trocar::warnings GTest::gtest GTest::gtest_main
  trocar::dds trocar::ros_tap trocar::plant trocar::bridge nlohmann_json::nlohmann_json
  trocar::test_process)
target_include_directories(ros2_foxglove_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/integration)
add_dependencies(ros2_foxglove_test trocard trocarctl trocar-ros-tap)
target_compile_definitions(ros2_foxglove_test PRIVATE
  TROCAR_IT_TROCARD="$<TARGET_FILE:trocard>"
  TROCAR_IT_TROCARCTL="$<TARGET_FILE:trocarctl>"
  TROCAR_IT_LOOPBACK_CONFIG="${TROCAR_ROS2_LOOPBACK}"
  TROCAR_IT_SIM_CONFIG="${PROJECT_SOURCE_DIR}/daemon/app/config/trocard-sim.yaml"
  TROCAR_ROS_TAP="$<TARGET_FILE:trocar-ros-tap>"
  TROCAR_ROS2_NODE="${TROCAR_NODE}"
  TROCAR_ROS2_SCRIPTS="${PROJECT_SOURCE_DIR}/tools/ros2/node"
  TROCAR_ROS2_NODE_MODULES="${TROCAR_ROS2_NODE_DIR}/node_modules")
foreach(case
    Ros2ProfileTest.EveryPublishedTopicDecodesWithFoxgloveToTheNativeTelemetryOfTheSameTick
    Ros2ProfileTest.CommandsEncodedWithFoxgloveMoveTheArmAndMalformedOnesChangeNothing)
  add_test(NAME ros2_foxglove.${case} COMMAND ros2_foxglove_test --gtest_filter=${case} --gtest_color=no)
  # Runs trocard at 1 kHz and streams into it: alone, as the streaming integration tests are.
  set_tests_properties(ros2_foxglove.${case} PROPERTIES FIXTURES_REQUIRED ros2_node RUN_SERIAL TRUE
    TIMEOUT 180 LABELS "ros2;integration;dds"
    ENVIRONMENT "CYCLONEDDS_URI=file://${TROCAR_ROS2_LOOPBACK};NODE_PATH=${TROCAR_ROS2_NODE_DIR}/node_modules")
endforeach()
