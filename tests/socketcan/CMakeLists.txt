# trocar::socketcan tests. Pure ones (frames, error-frame decoding, open errors) run everywhere;
# the vcan ones skip where the kernel has no CAN and run for real inside the qemu HIL guest
# (tests/hil: TROCAR_REQUIRE_VCAN=1 socketcan_test).
set(_alloc_deps "")
if(NOT TROCAR_SANITIZE)
  set(_alloc_deps trocar::test_alloc)  # replaces malloc: never under sanitizers.
endif()
trocar_add_gtest(socketcan_test SOURCES frame_test.cpp channel_test.cpp
  DEPS trocar::socketcan ${_alloc_deps})
if(NOT TROCAR_SANITIZE)
  target_compile_definitions(socketcan_test PRIVATE TROCAR_HAVE_TEST_ALLOC=1)
endif()
