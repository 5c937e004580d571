# trocarctl: the command-line DDS client of trocard, and trocar-dds-bench. The client
# side lives in trocar::ctl so both executables (and the integration tests) share it.
find_package(CLI11 REQUIRED)
trocar_add_library(ctl
  SOURCES src/client.cpp src/trajectory_file.cpp src/recorder.cpp src/paper.cpp
    src/arm_session.cpp src/identify.cpp src/hand.cpp src/hand_file.cpp src/stream_schedule.cpp
    src/teleop.cpp
  PUBLIC_DEPS trocar::dds trocar::trajectory trocar::scenario trocar::identify
  PRIVATE_DEPS trocar::config trocar::plant)
trocar_add_executable(trocarctl SOURCES src/main.cpp
  DEPS trocar::ctl trocar::reference trocar::record CLI11::CLI11)
trocar_add_executable(trocar-dds-bench SOURCES src/bench_main.cpp src/ros2_bench.cpp
  DEPS trocar::ctl trocar::ros2_idl CLI11::CLI11)
