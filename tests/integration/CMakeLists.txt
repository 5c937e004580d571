# Integration tests: real trocard and trocarctl processes, real Cyclone DDS on loopback.
# Each test case is its own ctest test (with its own DDS domain id, see harness.hpp), so
# `ctest -j2` runs them side by side; the harness asserts the loopback config.
if(NOT TARGET trocard OR NOT TARGET trocarctl)
  message(STATUS "tests/integration: trocard or trocarctl not in this build; skipped")
  return()
endif()
set(TROCAR_IT_LOOPBACK_CONFIG ${PROJECT_SOURCE_DIR}/tools/config/cyclonedds-loopback.xml)

# trocar_add_integration_test(<exe> SOURCES ... DEPS ... TIMEOUT s CASES Suite.Case ...): one
# executable that starts the real trocard/trocarctl, and one ctest test per case (none: the
# executable whole is one test, named integration.<exe>).
function(trocar_add_integration_test exe)
  cmake_parse_arguments(IT "" "TIMEOUT;NAME" "SOURCES;DEPS;CASES" ${ARGN})
  add_executable(${exe} ${IT_SOURCES})
  target_link_libraries(${exe} PRIVATE trocar::warnings GTest::gtest GTest::gtest_main
                        trocar::test_process ${IT_DEPS})
  add_dependencies(${exe} trocard trocarctl)
  target_compile_definitions(${exe} PRIVATE
    TROCAR_IT_TROCARD="$<TARGET_FILE:trocard>"
    TROCAR_IT_TROCARCTL="$<TARGET_FILE:trocarctl>"
    TROCAR_IT_LOOPBACK_CONFIG="${TROCAR_IT_LOOPBACK_CONFIG}"
    TROCAR_IT_SIM_CONFIG="${PROJECT_SOURCE_DIR}/daemon/app/config/trocard-sim.yaml")
  set(names)
  if(IT_CASES)
    foreach(case ${IT_CASES})
      add_test(NAME integration.${case} COMMAND ${exe} --gtest_filter=${case} --gtest_color=no)
      list(APPEND names integration.${case})
    endforeach()
  else()
    add_test(NAME integration.${IT_NAME} COMMAND ${exe} --gtest_color=no)
    list(APPEND names integration.${IT_NAME})
  endif()
  set_tests_properties(${names} PROPERTIES TIMEOUT ${IT_TIMEOUT} LABELS "integration;dds"
    ENVIRONMENT "CYCLONEDDS_URI=file://${TROCAR_IT_LOOPBACK_CONFIG}")
endfunction()

trocar_add_integration_test(integration_test
  SOURCES integration_test.cpp
  DEPS trocar::ctl trocar::dds trocar::reference
  TIMEOUT 120
  CASES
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
    UsageTest.BadOptionsAndFilesExitTwoNamingWhatAndWhy
    InstrumentTest.RunPaperAndRecordReportMotorLinkAndToolTipSideBySide
    IdentifyTest.FindsJoint10StiffnessOnTheDaemonAndRefusesJoint11FromMotorDataNamingWhy)

# Nothing silently lost: bursts, discovery, liveliness (raw DDS clients on the QoS table).
trocar_add_executable(reply_reader_client SOURCES reply_reader_client.cpp DEPS trocar::dds)
trocar_add_integration_test(delivery_test
  SOURCES delivery_test.cpp
  DEPS trocar::ctl trocar::dds
  TIMEOUT 180
  CASES
    BurstTest.EveryCommandOfABurstGetsExactlyOneReplyAndAnEstopInItIsExecuted
    BurstTest.EveryReplyOfABurstReachesAClientWhoseSocketDropsDatagrams
    StalledReaderTest.AReaderThatAcknowledgesNothingDoesNotHoldTheRepliesOfOthers
    BurstTest.EveryTrajectoryOfABurstGetsAStatus
    DiscoveryTest.ReplyReachesAReaderTheDaemonDiscoversAfterItTookTheRequest
    DiscoveryTest.CtlWaitsForTheDaemonNotForARecordersReaderAndAnUnrelatedReplyWriter
    ClientLostTest.LiveClientIsNotDeclaredLostWhileAKilledOneIsWithinItsLease)
add_dependencies(delivery_test reply_reader_client)
target_compile_definitions(delivery_test PRIVATE
  TROCAR_IT_REPLY_READER="$<TARGET_FILE:reply_reader_client>")

# Samples Cyclone drops while deserializing (enums out of range): its own executable, so it
# never shares a process with a client whose topics use the exact descriptors.
trocar_add_integration_test(malformed_sample_test
  SOURCES malformed_sample_test.cpp
  DEPS trocar::dds
  TIMEOUT 120
  NAME MalformedSampleTest)

# A console's stream (servo_jp, interpolate_jp, move_jp) to the real daemon over DDS.
trocar_add_integration_test(stream_integration_test
  SOURCES stream_integration_test.cpp
  DEPS trocar::dds trocar::bridge trocar::ctl
  TIMEOUT 120
  CASES
    StreamTest.ServoStreamIsFollowedThenTheArmHoldsWithinTheDeadlineAfterItStops
    StreamTest.EveryUnsafeOrMalformedSampleIsRefusedWithItsReasonAndTheStreamGoesOn
    StreamTest.ASecondConsoleIsRefusedAndBothSeeWhyUntilTheFirstStreamEnds
    StreamTest.StreamTrajectoryMoveAndStreamAgainFollowEachOtherWithoutAStep
    StreamTest.AConsoleKilledMidStreamMakesTheArmHoldWithinTheDeadline)

# The test console (trocarctl servo / move) against a real trocard: what it writes, and the
# daemon following it.
trocar_add_integration_test(teleop_test
  SOURCES teleop_test.cpp
  DEPS trocar::ctl trocar::dds
  TIMEOUT 180
  CASES
    ConsoleTest.StreamsTheHandFromTheRestingSetpointWithIncreasingNumbersAndLeavesDropsOut
    TeleopTest.ServoStreamIsTrackedOnTheLinkSideAndTheArmHoldsWithinTheDeadlineAfterIt
    TeleopTest.AConsoleStreamsAgainUnderItsIdAfterItsStreamEndedAndThenMoves
    TeleopTest.AHandFileIsStreamedFromTheSetpointAndAcceptedWhole
    TeleopTest.BadHandFilesAndOptionsExitTwoNamingWhatAndWhy)

# The streaming cases judge a console (an ordinary process) streaming at 1 kHz through the
# daemon's service thread: run alone, as runtime_loop_test is, so a parallel test cannot stall
# either past the stream's deadline (the daemon would then hold, as it must, and the case could
# not judge what it checks).
set_tests_properties(
  integration.StreamTest.ServoStreamIsFollowedThenTheArmHoldsWithinTheDeadlineAfterItStops
  integration.StreamTest.EveryUnsafeOrMalformedSampleIsRefusedWithItsReasonAndTheStreamGoesOn
  integration.StreamTest.ASecondConsoleIsRefusedAndBothSeeWhyUntilTheFirstStreamEnds
  integration.StreamTest.StreamTrajectoryMoveAndStreamAgainFollowEachOtherWithoutAStep
  integration.StreamTest.AConsoleKilledMidStreamMakesTheArmHoldWithinTheDeadline
  integration.TeleopTest.ServoStreamIsTrackedOnTheLinkSideAndTheArmHoldsWithinTheDeadlineAfterIt
  integration.TeleopTest.AConsoleStreamsAgainUnderItsIdAfterItsStreamEndedAndThenMoves
  integration.TeleopTest.AHandFileIsStreamedFromTheSetpointAndAcceptedWhole
  PROPERTIES RUN_SERIAL TRUE)

# The ROS 2 / CRTK profile of the real daemon, spoken with the ROS 2 C types (idl/ros2.idl).
trocar_add_integration_test(ros2_integration_test
  SOURCES ros2_integration_test.cpp
  DEPS trocar::dds trocar::bridge trocar::ros2
  TIMEOUT 120
  CASES
    Ros2ProfileTest.EnablesByStateCommandLatchesTheStateAndMeasuredJsIsTheNativeTelemetry
    Ros2ProfileTest.ServoJpDrivesTheArmMoveJpArrivesAndBadSamplesAreRefusedChangingNothing)
# The identification fits the motor's data within stretches of consecutive ticks: a parallel
# daemon's load cuts the recording into stretches too short to tell the two-mass model from a
# rigid joint (CI, once: 49 overruns in 9 s, 25 % explained where 30 % is needed). Run alone.
set_tests_properties(
  integration.IdentifyTest.FindsJoint10StiffnessOnTheDaemonAndRefusesJoint11FromMotorDataNamingWhy
  PROPERTIES RUN_SERIAL TRUE)

# Its stream is a 1 kHz console in an ordinary process: run alone, as the streaming cases above.
set_tests_properties(
  integration.Ros2ProfileTest.ServoJpDrivesTheArmMoveJpArrivesAndBadSamplesAreRefusedChangingNothing
  PROPERTIES RUN_SERIAL TRUE)

# What trocard says it runs (DaemonInfo), what it has learned (WeightsDigest, the final one the
# saved weights), and the reliable set points.
trocar_add_integration_test(daemon_info_test
  SOURCES daemon_info_test.cpp
  DEPS trocar::app trocar::bridge trocar::dds trocar::control
  TIMEOUT 120
  CASES
    DaemonInfoTest.ALateReaderGetsTheConfigFileAsReadTheOverridesAndTheStartingWeights
    DaemonInfoTest.AConfigTooLongForTheSampleIsRefusedAtStartNamingTheFileAndItsLength
    WeightsDigestTest.ArrivesEachStatusPeriodChangesWhileLearningAndTheFinalOneIsTheSavedFile
    ReliableSetpointTest.EveryTickArrivesOnceAndInOrderOverSeconds)
