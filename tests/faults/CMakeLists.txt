# The fault matrix: one table-driven suite on the sim backend. Each row runs
# the real daemon (runtime::Service: control loop on its RT thread, supervisor, DDS bridge) on its
# own DDS domain, injects one fault while a trajectory is in flight and checks the reaction, its
# figures in control cycles, the fault code as a separate DDS reader receives it, and that the
# trajectory got exactly one outcome and every command a reply. docs/SAFETY.md has the table.
set(TROCAR_FAULTS_LOOPBACK_CONFIG ${PROJECT_SOURCE_DIR}/tools/config/cyclonedds-loopback.xml)
trocar_add_executable(fault_matrix_test SOURCES fault_matrix_test.cpp stall_hold_test.cpp
  DEPS trocar::app trocar::runtime trocar::test_loop_faults trocar::bridge trocar::dds trocar::sim_bus trocar::plant
       GTest::gtest GTest::gtest_main)
target_compile_definitions(fault_matrix_test PRIVATE
  TROCAR_FAULTS_SIM_CONFIG="${PROJECT_SOURCE_DIR}/daemon/app/config/trocard-sim.yaml"
  TROCAR_FAULTS_LOOPBACK_CONFIG="${TROCAR_FAULTS_LOOPBACK_CONFIG}")
add_test(NAME fault_matrix_sim COMMAND fault_matrix_test --gtest_color=no)
# Real 1 kHz RT thread per row: run alone so a parallel test cannot steal its CPU (the figures are
# in cycles, but a starved service thread would delay the injection and the DDS samples).
set_tests_properties(fault_matrix_sim PROPERTIES TIMEOUT 180 LABELS "faults" RUN_SERIAL TRUE
  ENVIRONMENT "CYCLONEDDS_URI=file://${TROCAR_FAULTS_LOOPBACK_CONFIG}")

# The stream rows of the fault matrix: a console's stream through the real control loop (shipped
# sim config and models, the StreamGate in front, its events drained as the bridge does) in
# simulated time, so every figure is an exact count of cycles; docs/SAFETY.md has the table.
trocar_add_executable(stream_fault_test SOURCES stream_fault_test.cpp
  DEPS trocar::app trocar::runtime trocar::stream trocar::sim_bus trocar::plant
       GTest::gtest GTest::gtest_main)
target_compile_definitions(stream_fault_test PRIVATE
  TROCAR_FAULTS_SIM_CONFIG="${PROJECT_SOURCE_DIR}/daemon/app/config/trocard-sim.yaml")
add_test(NAME fault_matrix_stream COMMAND stream_fault_test --gtest_color=no)
set_tests_properties(fault_matrix_stream PROPERTIES TIMEOUT 180 LABELS "faults")
