# Hardware-in-the-loop on a kernel vcan. This CI host's kernel has no CAN, so the tests
# run inside a Debian kernel under qemu (TCG) through run-in-qemu.sh; it needs qemu-system-x86,
# linux-image-amd64 and busybox-static, and fails (never skips) when they are missing.
# Build the binaries first: cmake --build . --target hil_canopen_test socketcan_test trocar-sim-drive
trocar_add_executable(hil_canopen_test SOURCES hil_canopen_test.cpp
  DEPS trocar::canopen GTest::gtest GTest::gmock GTest::gtest_main)
if(NOT TROCAR_SANITIZE)  # trocar::test_alloc replaces malloc: never under sanitizers.
  target_link_libraries(hil_canopen_test PRIVATE trocar::test_alloc)
  target_compile_definitions(hil_canopen_test PRIVATE TROCAR_HAVE_TEST_ALLOC=1)
endif()

add_test(NAME hil_canopen_vcan_qemu
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run-in-qemu.sh --timeout 240
    --bin $<TARGET_FILE:trocar-sim-drive>
    --bin $<TARGET_FILE:socketcan_test>
    --bin $<TARGET_FILE:hil_canopen_test>
    --run "TROCAR_REQUIRE_VCAN=1 socketcan_test --gtest_color=no"
    --run "TROCAR_REQUIRE_VCAN=1 TROCAR_DRIVE_EMULATOR=/bin/trocar-sim-drive hil_canopen_test --gtest_color=no")
# RUN_SERIAL: the guest's two emulated CPUs are two host threads; with other tests (some with
# SCHED_FIFO control threads) sharing this 2-core host, TCG stalls the guest for tens to hundreds
# of ms and no real-time loop inside it keeps its period.
set_tests_properties(hil_canopen_vcan_qemu PROPERTIES TIMEOUT 300 LABELS "hil;qemu" RUN_SERIAL TRUE)

# The whole arm over two CAN FD buses (CanopenLayoutBus) against one trocar-sim-drive per bus on
# vcan0 and vcan1 (both mtu 72, the runner's default): boot, enable, track, bus-off and heartbeat loss on one bus
# stop every bus; prints per bus frames and bits per cycle, load at 1 kHz, SYNC -> all TPDOs.
trocar_add_executable(hil_layout_test SOURCES hil_layout_test.cpp
  DEPS trocar::canopen GTest::gtest GTest::gmock GTest::gtest_main)
add_test(NAME hil_layout_fd_qemu
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run-in-qemu.sh --timeout 300 --smp 1
    --bin $<TARGET_FILE:trocar-sim-drive>
    --bin $<TARGET_FILE:hil_layout_test>
    --run "TROCAR_REQUIRE_VCAN=1 TROCAR_DRIVE_EMULATOR=/bin/trocar-sim-drive hil_layout_test --gtest_color=no")
set_tests_properties(hil_layout_fd_qemu PROPERTIES TIMEOUT 360 LABELS "hil;qemu" RUN_SERIAL TRUE)

# The REAL daemon over CAN: runtime::Service on the canopen backend (config
# trocard-canopen-hil.yaml, 4 ms) against trocar-sim-drive moving the project's plant
# (joints 10 and 11, one coupled plant per SYNC, RK4 steps of 0.2 ms), candump beside each test:
# tracking the smoothed sawtooth in adaptive mode with an RMSE bound, drive heartbeat loss, EMCY,
# bus-off error frame, TPDO drops, and the daemon SIGKILLed. The HilReferenceTest case runs the same config on the sim
# backend and needs no CAN (CTest hil_daemon_sim_reference, on the host).
# Build: cmake --build . --target hil_daemon_test trocar-sim-drive
trocar_add_executable(hil_daemon_test SOURCES hil_daemon_test.cpp
  DEPS trocar::app trocar::scenario trocar::canopen trocar::test_loop_faults GTest::gtest
       GTest::gtest_main)
target_compile_definitions(hil_daemon_test PRIVATE
  TROCAR_HIL_CONFIG_DEFAULT="${CMAKE_CURRENT_SOURCE_DIR}/trocard-canopen-hil.yaml"
  TROCAR_CART_CONFIG_EXAMPLE="${PROJECT_SOURCE_DIR}/drivers/canopen/config/trocard-can0.example.yaml")
add_test(NAME hil_daemon_sim_reference
  COMMAND hil_daemon_test --gtest_color=no --gtest_filter=HilReferenceTest.*)
set_tests_properties(hil_daemon_sim_reference PROPERTIES TIMEOUT 120 LABELS "hil")

find_program(TROCAR_CANDUMP candump)
if(NOT TROCAR_CANDUMP)
  set(TROCAR_CANDUMP /usr/bin/candump)  # can-utils; the test fails (never skips) without it
endif()
find_program(TROCAR_CANSEND cansend)
if(NOT TROCAR_CANSEND)
  set(TROCAR_CANSEND /usr/bin/cansend)  # can-utils: another sender on the bus
endif()
# One emulated CPU (--smp 1): measured on this 2-core host, multi-threaded TCG with two vCPUs
# gave the guest's control loop a wake-up p99 of 14 ms and 89 overruns per 7 s run; one vCPU (the
# daemon's RT thread preempting the emulator inside the guest, as priorities say) 0.3-5 ms and
# 0-6 overruns, with the tracking RMSE of the sim backend.
add_test(NAME hil_daemon_vcan_qemu
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run-in-qemu.sh --timeout 400 --smp 1
    --bin $<TARGET_FILE:trocar-sim-drive>
    --bin $<TARGET_FILE:hil_daemon_test>
    --bin $<TARGET_FILE:trocard>
    --bin $<TARGET_FILE:trocarctl>
    --bin ${TROCAR_CANDUMP}
    --bin ${TROCAR_CANSEND}
    --file ${CMAKE_CURRENT_SOURCE_DIR}/trocard-canopen-hil.yaml
    --run "TROCAR_REQUIRE_VCAN=1 TROCAR_HIL_CONFIG=/data/trocard-canopen-hil.yaml TROCAR_DRIVE_EMULATOR=/bin/trocar-sim-drive TROCAR_CANDUMP=/bin/candump TROCAR_CANSEND=/bin/cansend TROCAR_TROCARD=/bin/trocard TROCAR_TROCARCTL=/bin/trocarctl hil_daemon_test --gtest_color=no --gtest_filter=HilDaemonTest.*:Shipped/HilTrocardFaultTest.*")
set_tests_properties(hil_daemon_vcan_qemu PROPERTIES TIMEOUT 450 LABELS "hil;qemu" RUN_SERIAL TRUE)
