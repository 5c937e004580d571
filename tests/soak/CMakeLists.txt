# Bounded soak: the real trocard process on the sim backend, driven over DDS on loopback
# by a seeded random stream of valid and invalid trajectories, commands, mode switches and the
# faults a client can reach, for TROCAR_SOAK_SECONDS (whole test, start-up and shutdown included).
# See soak_test.cpp for what is asserted. Runs in every build that has trocard and trocarctl,
# the ASan stage of tools/sanitize.sh included (label soak, not integration).
if(NOT TARGET trocard OR NOT TARGET trocarctl)
  message(STATUS "tests/soak: trocard or trocarctl not in this build; skipped")
  return()
endif()
set(_soak_loopback ${PROJECT_SOURCE_DIR}/tools/config/cyclonedds-loopback.xml)

add_executable(soak_test soak_test.cpp)
# harness.hpp (Process, Harness, loopback assertion) is shared with the integration tests.
target_include_directories(soak_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/integration)
target_link_libraries(soak_test PRIVATE trocar::warnings GTest::gtest trocar::ctl trocar::dds
                      trocar::test_process)
# The daemon is trocard-fault-hooks (tests/assets/runtime): the shipped main plus the one loop
# stall the soak arms from the command line.
add_dependencies(soak_test trocard-fault-hooks trocarctl)
target_compile_definitions(soak_test PRIVATE
  TROCAR_IT_TROCARD="$<TARGET_FILE:trocard-fault-hooks>"
  TROCAR_IT_TROCARCTL="$<TARGET_FILE:trocarctl>"
  TROCAR_IT_LOOPBACK_CONFIG="${_soak_loopback}"
  TROCAR_IT_SIM_CONFIG="${PROJECT_SOURCE_DIR}/daemon/app/config/trocard-sim.yaml"
  TROCAR_SOAK_PLANT_FILE="${PROJECT_SOURCE_DIR}/sim/plant/config/laparoscopic_arm.yaml")

# 60 s in CI (the test's whole wall time, so the suite's cost stays ≤ 60 s per build); longer
# runs: TROCAR_SOAK_SECONDS=3600 build/bin/soak_test, or --soak-seconds 3600.
add_test(NAME soak_sim COMMAND soak_test --gtest_color=no)
set_tests_properties(soak_sim PROPERTIES TIMEOUT 150 LABELS "soak;dds"
  ENVIRONMENT "CYCLONEDDS_URI=file://${_soak_loopback};TROCAR_SOAK_SECONDS=60")
