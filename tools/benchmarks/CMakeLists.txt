# Google Benchmark targets (figures, not tests): results go to docs/BENCHMARKS.md.
if(TROCAR_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  trocar_add_executable(control_step_bench SOURCES control_step_bench.cpp
    DEPS trocar::control benchmark::benchmark)
endif()
