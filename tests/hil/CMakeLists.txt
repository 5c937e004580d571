# Hardware-in-the-loop on a kernel vcan (issue 6). This CI host's kernel has no CAN, so the tests
# run inside a Debian kernel under qemu (TCG) through run-in-qemu.sh; it needs qemu-system-x86,
# linux-image-amd64 and busybox-static, and fails (never skips) when they are missing.
# Build the binaries first: cmake --build . --target hil_canopen_test socketcan_test trocar-drive-emulator
trocar_add_executable(hil_canopen_test SOURCES hil_canopen_test.cpp
  DEPS trocar::canopen GTest::gtest GTest::gmock GTest::gtest_main)
if(NOT TROCAR_SANITIZE)  # trocar::test_alloc replaces malloc: never under sanitizers.
  target_link_libraries(hil_canopen_test PRIVATE trocar::test_alloc)
  target_compile_definitions(hil_canopen_test PRIVATE TROCAR_HAVE_TEST_ALLOC=1)
endif()

add_test(NAME hil_canopen_vcan_qemu
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run-in-qemu.sh --timeout 240
    --bin $<TARGET_FILE:trocar-drive-emulator>
    --bin $<TARGET_FILE:socketcan_test>
    --bin $<TARGET_FILE:hil_canopen_test>
    --run "TROCAR_REQUIRE_VCAN=1 socketcan_test --gtest_color=no"
    --run "TROCAR_REQUIRE_VCAN=1 TROCAR_DRIVE_EMULATOR=/bin/trocar-drive-emulator hil_canopen_test --gtest_color=no")
set_tests_properties(hil_canopen_vcan_qemu PROPERTIES TIMEOUT 300 LABELS "hil;qemu")
