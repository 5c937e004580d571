# Unit tests of trocar::canopen and trocar::sim_drive: no CAN socket, no kernel (the
# in-memory loopback bus of trocar::test_canopen_assets stands in for SocketCAN).
trocar_add_gtest(canopen_test
  SOURCES codec_test.cpp cia402_test.cpp canopen_bus_test.cpp drive_emulator_test.cpp
    link_encoder_test.cpp bus_layout_test.cpp layout_bus_test.cpp identity_test.cpp
  DEPS trocar::canopen trocar::sim_drive trocar::test_canopen_assets)
# The shipped layouts whose bus loads docs/BENCHMARKS.md quotes.
target_compile_definitions(canopen_test PRIVATE
  TROCAR_CANOPEN_CONFIG_DIR="${PROJECT_SOURCE_DIR}/drivers/canopen/config")

# trocar::test_alloc replaces malloc: keep it out of sanitizer builds.
if(NOT TROCAR_SANITIZE)
  trocar_add_gtest(canopen_alloc_test SOURCES alloc_test.cpp
    DEPS trocar::canopen trocar::sim_drive trocar::test_canopen_assets trocar::test_alloc)
endif()
