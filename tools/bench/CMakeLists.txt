# trocar-bench: offline, deterministic reproduction of the paper's Table 2 / Figures 8–23 on the
# simulated plant with the control core's controllers (issue 3).
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
trocar_add_executable(trocar-bench
  SOURCES src/main.cpp src/scenario.cpp src/report.cpp src/arm.cpp src/replay.cpp src/recording.cpp
  DEPS trocar::plant trocar::control trocar::reference trocar::scenario_arm CLI11::CLI11
    Threads::Threads trocar::mcap trocar::dds trocar::config)
target_include_directories(trocar-bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
