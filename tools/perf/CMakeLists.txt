# trocar-perf: the daemon's performance measured beside the machine's own limits in the
# same run — wake-up latency vs cyclictest, tick cost vs a FLOP bound, memory, allocations, arms
# per host, the offline paper benchmark, DDS (ddsperf + trocar-dds-bench, loopback only) and, when
# available, CAN. Prints Markdown or JSON.
# `trocar-bench perf` is meant to forward to this executable.
#
# It counts heap allocations with trocar::test_alloc (tools/alloc_counter, a measuring aid that is
# never linked into the daemon).
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
trocar_add_executable(trocar-perf
  SOURCES src/main.cpp src/report.cpp src/probes.cpp src/arm.cpp src/flops.cpp
  DEPS trocar::app trocar::control trocar::ideal_bus trocar::test_alloc CLI11::CLI11
    Threads::Threads)
target_include_directories(trocar-perf PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# The loopback-only Cyclone config that ddsperf uses (the one every DDS test uses).
target_compile_definitions(trocar-perf PRIVATE TROCAR_PERF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# `trocar-bench perf` execs this binary: build it with trocar-bench.
if(TARGET trocar-bench)
  add_dependencies(trocar-bench trocar-perf)
endif()
