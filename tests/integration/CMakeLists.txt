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

add_executable(delivery_test delivery_test.cpp)
target_link_libraries(delivery_test PRIVATE trocar::warnings GTest::gtest GTest::gtest_main
                      trocar::ctl trocar::dds)
add_dependencies(delivery_test trocard trocarctl)
target_compile_definitions(delivery_test PRIVATE
  TROCAR_IT_TROCARD="$<TARGET_FILE:trocard>"
  TROCAR_IT_TROCARCTL="$<TARGET_FILE:trocarctl>"
  TROCAR_IT_LOOPBACK_CONFIG="${TROCAR_IT_LOOPBACK_CONFIG}")
foreach(case
    BurstTest.EveryCommandOfABurstGetsExactlyOneReplyAndAnEstopInItIsExecuted
    BurstTest.EveryTrajectoryOfABurstGetsAStatus
    DiscoveryTest.ReplyReachesAReaderTheDaemonDiscoversAfterItTookTheRequest
    ClientLostTest.LiveClientIsNotDeclaredLostWhileAKilledOneIsWithinItsLease)
  add_test(NAME integration.${case} COMMAND delivery_test --gtest_filter=${case} --gtest_color=no)
  set_tests_properties(integration.${case} PROPERTIES TIMEOUT 180 LABELS "integration;dds"
    ENVIRONMENT "CYCLONEDDS_URI=file://${TROCAR_IT_LOOPBACK_CONFIG}")
endforeach()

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

# Samples Cyclone drops while deserializing (enums out of range): its own executable, so it
# never shares a process with a client whose topics use the exact descriptors.
add_executable(malformed_sample_test malformed_sample_test.cpp)
target_link_libraries(malformed_sample_test PRIVATE trocar::warnings GTest::gtest
                      GTest::gtest_main trocar::dds)
add_dependencies(malformed_sample_test trocard trocarctl)
target_compile_definitions(malformed_sample_test PRIVATE
  TROCAR_IT_TROCARD="$<TARGET_FILE:trocard>"
  TROCAR_IT_TROCARCTL="$<TARGET_FILE:trocarctl>"
  TROCAR_IT_LOOPBACK_CONFIG="${TROCAR_IT_LOOPBACK_CONFIG}")
add_test(NAME integration.MalformedSampleTest COMMAND malformed_sample_test --gtest_color=no)
set_tests_properties(integration.MalformedSampleTest PROPERTIES TIMEOUT 120
  LABELS "integration;dds" ENVIRONMENT "CYCLONEDDS_URI=file://${TROCAR_IT_LOOPBACK_CONFIG}")
