# DDS tests: conversions, and every type and QoS through real Cyclone DDS on loopback.
# Every participant uses the project's loopback config (tools/config/cyclonedds-loopback.xml),
# passed explicitly and also through CYCLONEDDS_URI; the domain id is per test process.
set(TROCAR_DDS_LOOPBACK_CONFIG ${PROJECT_SOURCE_DIR}/tools/config/cyclonedds-loopback.xml)

# The second process of the cross-process test (publishes one trajectory, waits to be killed).
trocar_add_executable(dds_test_peer SOURCES dds_test_peer.cpp DEPS trocar::dds)

# A peer built against JointTelemetry as v1 first shipped it (appendable compatibility both ways).
find_package(CycloneDDS REQUIRED)
idlc_generate(TARGET trocar_idl_before_link
              FILES ${CMAKE_CURRENT_SOURCE_DIR}/v1_before_link/telemetry_before_link.idl
              WARNINGS no-implicit-extensibility)
add_executable(old_layout_peer old_layout_peer.cpp)
target_link_libraries(old_layout_peer PRIVATE trocar_idl_before_link CycloneDDS::ddsc)

trocar_add_gtest(dds_test
  SOURCES convert_test.cpp round_trip_test.cpp qos_test.cpp config_test.cpp peer_process_test.cpp
          old_layout_test.cpp
  DEPS trocar::dds trocar::rt
  TIMEOUT 120)
add_dependencies(dds_test dds_test_peer old_layout_peer)
target_compile_definitions(dds_test PRIVATE
  TROCAR_DDS_LOOPBACK_CONFIG="${TROCAR_DDS_LOOPBACK_CONFIG}"
  TROCAR_DDS_TEST_PEER="$<TARGET_FILE:dds_test_peer>"
  TROCAR_DDS_OLD_LAYOUT_PEER="$<TARGET_FILE:old_layout_peer>")
set_tests_properties(dds_test PROPERTIES
  ENVIRONMENT "CYCLONEDDS_URI=file://${TROCAR_DDS_LOOPBACK_CONFIG}")

# The recogniser of Cyclone's deserialization warning, the monitor's log sink, and Cyclone's
# writer-side enum check (one local participant on loopback).
trocar_add_gtest(dds_malformed_samples_test
  SOURCES malformed_samples_test.cpp
  DEPS trocar::dds
  TIMEOUT 60)
target_compile_definitions(dds_malformed_samples_test PRIVATE
  TROCAR_DDS_LOOPBACK_CONFIG="${TROCAR_DDS_LOOPBACK_CONFIG}")
set_tests_properties(dds_malformed_samples_test PROPERTIES
  ENVIRONMENT "CYCLONEDDS_URI=file://${TROCAR_DDS_LOOPBACK_CONFIG}")
