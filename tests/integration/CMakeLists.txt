# Integration tests (issue 5): real trocard and trocarctl processes, real Cyclone DDS on loopback.
# Each test case is its own ctest test (with its own DDS domain id, see harness.hpp), so
# `ctest -j2` runs them side by side; the harness asserts the loopback config.
if(NOT TARGET trocard OR NOT TARGET trocarctl)
  message(STATUS "tests/integration: trocard or trocarctl not in this build; skipped")
  return()
endif()
set(TROCAR_IT_LOOPBACK_CONFIG ${PROJECT_SOURCE_DIR}/tools/config/cyclonedds-loopback.xml)

add_executable(integration_test integration_test.cpp)
target_link_libraries(integration_test PRIVATE trocar::warnings GTest::gtest GTest::gtest_main
                      trocar::ctl trocar::dds trocar::reference)
add_dependencies(integration_test trocard trocarctl)
target_compile_definitions(integration_test PRIVATE
  TROCAR_IT_TROCARD="$<TARGET_FILE:trocard>"
  TROCAR_IT_TROCARCTL="$<TARGET_FILE:trocarctl>"
  TROCAR_IT_LOOPBACK_CONFIG="${TROCAR_IT_LOOPBACK_CONFIG}")

foreach(case
    HarnessTest.UsesOnlyTheLoopbackConfig
    EndToEndTest.EnableSendSucceedsRecordsEveryTickOfTheTrajectoryAndStatusGoesTrackingThenEnabled
    RejectionTest.EveryBadTrajectoryAndCommandIsRejectedWithItsReasonAndTheRunningOneGoesOn
    ClientLostTest.KilledClientMidTrajectoryMakesTheDaemonHoldAndSayWhy
    ClientLostTest.ContinuePolicyKeepsTrackingAndReportsTheLoss
    LateJoinerTest.StatusSeesTheCurrentStateAtOnce
    TwoArmsTest.EachDaemonObeysOnlyItsOwnArmsCommands
    DaemonKilledTest.StatusExitsThreeWithinItsTimeoutAndWatcherReportsDeadlineMissed
    ShutdownTest.SigtermMidTrajectoryHoldsDisablesAndExitsZero
    RestartTest.KilledDaemonRestartsDisabledWithTheWeightsOfItsLastCleanStop
    UsageTest.BadOptionsAndFilesExitTwoNamingWhatAndWhy)
  add_test(NAME integration.${case} COMMAND integration_test --gtest_filter=${case} --gtest_color=no)
  set_tests_properties(integration.${case} PROPERTIES TIMEOUT 120 LABELS "integration;dds"
    ENVIRONMENT "CYCLONEDDS_URI=file://${TROCAR_IT_LOOPBACK_CONFIG}")
endforeach()
