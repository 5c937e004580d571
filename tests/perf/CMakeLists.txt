# perf_short: runs `trocar-perf --short --json` once (a few seconds) and checks that every row of
# the table is there with a numeric figure or an explicit "not measured" reason, and that every
# allocations-per-tick figure is 0. Figures are never compared with their targets (the
# benchmark never fails CI on a slow machine).
if(TARGET trocar-perf)
  add_test(NAME perf_short
    COMMAND ${CMAKE_COMMAND} -DPERF=$<TARGET_FILE:trocar-perf> -DBIN_DIR=${CMAKE_RUNTIME_OUTPUT_DIRECTORY}
            -DOUT=${CMAKE_CURRENT_BINARY_DIR}/perf_short.json
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_perf_json.cmake)
  set_tests_properties(perf_short PROPERTIES TIMEOUT 180 LABELS "perf" RUN_SERIAL TRUE)
endif()
