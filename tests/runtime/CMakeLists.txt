# The loop in simulated time (tick() driven by the test) and on its real RT thread.
trocar_add_gtest(runtime_loop_test PAUSE_BACKGROUND
  SOURCES control_loop_test.cpp
  DEPS trocar::app trocar::ideal_bus trocar::scenario trocar::plant trocar::test_alloc
  TIMEOUT 240)
# Timing-sensitive (real clock, RT thread): run alone so a parallel test cannot steal its CPU, and
# with tools/test.sh's background sanitizer build stopped (PAUSE_BACKGROUND): beside it the daemon
# case once woke 102 ms late and its steady RMSE was 3.5e-3 rad against 1e-4 without it.
set_tests_properties(runtime_loop_test PROPERTIES RUN_SERIAL TRUE)

# The whole tick's cost in instructions (single-stepped in a child with ptrace, never timed):
# linear in joints, allocation-free.
trocar_add_gtest(tick_cost_test
  SOURCES tick_cost_test.cpp
  DEPS trocar::app trocar::ideal_bus trocar::test_alloc
  TIMEOUT 240)
# The per-joint instruction budget holds for the build it was measured on only.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_BUILD_TYPE STREQUAL "Release" AND NOT TROCAR_SANITIZE
   AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  target_compile_definitions(tick_cost_test PRIVATE TROCAR_TICK_INSTRUCTION_BUDGET)
endif()

# The trocard process: sd_notify (READY, WATCHDOG while progressing, STOPPING) and SIGTERM.
trocar_add_gtest(trocard_process_test
  SOURCES trocard_process_test.cpp
  TIMEOUT 120)
# The stall case runs trocard-fault-hooks (tests/assets/runtime: the shipped main with a loop
# stall armed from the command line); every other case the shipped trocard.
target_compile_definitions(trocard_process_test PRIVATE TROCARD_PATH="$<TARGET_FILE:trocard>"
  TROCARD_FAULT_HOOKS_PATH="$<TARGET_FILE:trocard-fault-hooks>")
add_dependencies(trocard_process_test trocard trocard-fault-hooks)

# The HIL's adaptive config on the sim backend in simulated time, with the late cycles and late
# TPDOs of a loaded guest (deterministic: a seeded schedule).
trocar_add_gtest(late_master_test
  SOURCES late_master_test.cpp
  DEPS trocar::app trocar::scenario trocar::sim_bus trocar::plant
  TIMEOUT 300)
target_compile_definitions(late_master_test PRIVATE
  TROCAR_HIL_CONFIG_PATH="${PROJECT_SOURCE_DIR}/tests/hil/trocard-canopen-hil.yaml")

# A console's stream (servo, interpolate) through the real loop, the shipped config and models,
# in simulated time: tracking, the deadline hold, preemption by a trajectory and a move, no step.
trocar_add_gtest(stream_loop_test
  SOURCES stream_loop_test.cpp
  DEPS trocar::app trocar::sim_bus trocar::plant trocar::stream trocar::test_alloc
  TIMEOUT 120)

# The whole arm (the shipped trocard-sim-arm.yaml) on the sim backend in simulated time.
trocar_add_gtest(whole_arm_test
  SOURCES whole_arm_test.cpp
  DEPS trocar::app trocar::scenario_arm trocar::plant
  TIMEOUT 240)
target_compile_definitions(whole_arm_test PRIVATE
  TROCAR_SIM_ARM_CONFIG_PATH="${PROJECT_SOURCE_DIR}/daemon/app/config/trocard-sim-arm.yaml")
