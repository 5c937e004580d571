# trocar-view: its parts without a network (view_tests), and the live view against the real
# trocard over DDS on loopback, judged by independent clients — the npm Foxglove WebSocket client
# and headless Chromium (view_integration_test). The npm packages of the latter are installed by
# the fixture view.npm_ci from the committed lock file; if it cannot, the tests that need them
# fail (never skip).
if(NOT TARGET trocar-view)
  return()
endif()
find_package(nlohmann_json 3.10 REQUIRED)

trocar_add_gtest(view_tests
  SOURCES view_test.cpp
  DEPS trocar::view trocar::base nlohmann_json::nlohmann_json
  TIMEOUT 60)

if(NOT COMMAND trocar_add_integration_test)
  return()
endif()
find_program(TROCAR_NPM npm REQUIRED)
set(_view_npm_dir ${CMAKE_CURRENT_BINARY_DIR}/npm)
add_test(NAME view.npm_ci
  COMMAND ${CMAKE_COMMAND} -DNPM=${TROCAR_NPM} -DSRC=${CMAKE_CURRENT_SOURCE_DIR}
          -DDIR=${_view_npm_dir} -P ${CMAKE_CURRENT_SOURCE_DIR}/npm_ci.cmake)
set_tests_properties(view.npm_ci PROPERTIES FIXTURES_SETUP view_npm TIMEOUT 300 LABELS "view")

# The harness's Cyclone config (a variable of tests/integration's scope, so set here too).
set(TROCAR_IT_LOOPBACK_CONFIG ${PROJECT_SOURCE_DIR}/tools/config/cyclonedds-loopback.xml)
trocar_add_integration_test(view_integration_test
  SOURCES view_integration_test.cpp
  DEPS trocar::dds nlohmann_json::nlohmann_json
  TIMEOUT 180
  CASES
    FoxgloveClientTest.NormalClientGetsEveryTickInOrderOnJsonChannelsWithSchemas
    FoxgloveClientTest.ThrottledClientIsDecimatedAndCountedButGetsEveryStateMessage
    FoxgloveClientTest.PublishServiceAndParameterRequestsAreRefusedAndTheArmIsNotCommanded
    BrowserTest.PageDrawsCurrentTicksAndShowsTheArmsStateBesideAThrottledClient)
add_dependencies(view_integration_test trocar-view)
target_compile_definitions(view_integration_test PRIVATE
  TROCAR_VIEW_BIN="$<TARGET_FILE:trocar-view>"
  TROCAR_VIEW_NPM_DIR="${_view_npm_dir}"
  TROCAR_VIEW_SCRIPTS="${_view_npm_dir}")
foreach(case
    FoxgloveClientTest.NormalClientGetsEveryTickInOrderOnJsonChannelsWithSchemas
    FoxgloveClientTest.ThrottledClientIsDecimatedAndCountedButGetsEveryStateMessage
    FoxgloveClientTest.PublishServiceAndParameterRequestsAreRefusedAndTheArmIsNotCommanded
    BrowserTest.PageDrawsCurrentTicksAndShowsTheArmsStateBesideAThrottledClient)
  set_property(TEST integration.${case} APPEND PROPERTY FIXTURES_REQUIRED view_npm)
  set_property(TEST integration.${case} APPEND PROPERTY LABELS view)
endforeach()
