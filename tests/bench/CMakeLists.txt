# bench_paper_short: trocar-bench paper on short runs, its --json columns checked against bounds
# with margin (never exact values): link side and tool tip beside the motor side, the tip
# consistent with joint 10's lever, and every strategy measured on the same chirp window.
if(TARGET trocar-bench)
  add_test(NAME bench_paper_short
    COMMAND ${CMAKE_COMMAND} -DBENCH=$<TARGET_FILE:trocar-bench>
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_bench_json.cmake)
  set_tests_properties(bench_paper_short PROPERTIES TIMEOUT 120 LABELS "bench")
endif()
