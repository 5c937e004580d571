# Fuzz targets: one per input class, each with a seed corpus in corpus/<target>/.
#
# - TROCAR_FUZZ=ON with clang: every target is a libFuzzer binary in build/bin (fuzz_<name>),
#   built with -fsanitize=fuzzer (configure the tree with
#   -DTROCAR_SANITIZE=address,undefined,fuzzer-no-link so the libraries are instrumented too;
#   tools/sanitize.sh does).
# - Any compiler: fuzz_replay_<name> runs the same LLVMFuzzerTestOneInput over its committed
#   corpus and the reproducers in regressions/<name>/, as a ctest (label fuzz-replay); so every
#   build (GCC, ASan, TSan) checks the invariants on the seeds and on past findings.
# Reproducers of the fuzzers' findings (DISABLED_ while open; see findings_test.cpp).
trocar_add_gtest(fuzz_findings_test SOURCES findings_test.cpp
  DEPS trocar::trajectory trocar::safety trocar::app trocar::config trocar::dds TIMEOUT 60)

set(_fuzz_corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
set(_fuzz_regressions ${CMAKE_CURRENT_SOURCE_DIR}/regressions)

# FuzzedDataProvider.h ships with clang; GCC builds get it from there through a copy in the build
# tree (adding clang's include folder to GCC would pull in clang's own builtin headers).
find_file(TROCAR_FUZZED_DATA_PROVIDER fuzzer/FuzzedDataProvider.h
  HINTS ${CMAKE_CXX_COMPILER}/../../lib/clang
  PATHS /usr/lib/llvm-14/lib/clang/14.0.6/include /usr/lib/llvm-15/lib/clang/15.0.6/include
        /usr/lib/clang/14/include /usr/lib/clang/14.0.6/include
  NO_DEFAULT_PATH)
if(NOT TROCAR_FUZZED_DATA_PROVIDER)
  file(GLOB _fdp LIST_DIRECTORIES false /usr/lib/llvm-*/lib/clang/*/include/fuzzer/FuzzedDataProvider.h)
  if(_fdp)
    list(GET _fdp 0 _fdp)
    set(TROCAR_FUZZED_DATA_PROVIDER ${_fdp} CACHE FILEPATH "FuzzedDataProvider.h" FORCE)
  endif()
endif()
if(NOT TROCAR_FUZZED_DATA_PROVIDER)
  message(STATUS "tests/fuzz: FuzzedDataProvider.h not found (install clang); no fuzz targets")
  return()
endif()
set(_fuzz_include ${CMAKE_CURRENT_BINARY_DIR}/include)
configure_file(${TROCAR_FUZZED_DATA_PROVIDER} ${_fuzz_include}/fuzzer/FuzzedDataProvider.h COPYONLY)

# Open findings the targets tolerate (findings/OPEN), for the replay tests as for sanitize.sh.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS findings/OPEN)
file(STRINGS findings/OPEN _open REGEX "^F[0-9]+")
set(_fuzz_allow "")
foreach(_line IN LISTS _open)
  string(REGEX MATCH "^F[0-9]+" _id "${_line}")
  list(APPEND _fuzz_allow ${_id})
endforeach()
string(REPLACE ";" "," _fuzz_allow "${_fuzz_allow}")

set(_fuzz_with_libfuzzer OFF)
if(TROCAR_FUZZ AND CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  set(_fuzz_with_libfuzzer ON)
endif()

# trocar_add_fuzzer(<name> SOURCES ... DEPS ...): fuzz_<name> (libFuzzer, TROCAR_FUZZ + clang)
# and fuzz_replay_<name> (every build, a ctest over corpus/<name> and regressions/<name>).
function(trocar_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  if(_fuzz_with_libfuzzer)
    add_executable(fuzz_${name} ${ARG_SOURCES})
    target_include_directories(fuzz_${name} SYSTEM PRIVATE ${_fuzz_include})
    target_link_libraries(fuzz_${name} PRIVATE trocar::warnings ${ARG_DEPS})
    target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  endif()
  add_executable(fuzz_replay_${name} ${ARG_SOURCES} replay_main.cpp)
  target_include_directories(fuzz_replay_${name} SYSTEM PRIVATE ${_fuzz_include})
  target_link_libraries(fuzz_replay_${name} PRIVATE trocar::warnings ${ARG_DEPS})
  set(_dirs ${_fuzz_corpus}/${name})
  if(EXISTS ${_fuzz_regressions}/${name})
    list(APPEND _dirs ${_fuzz_regressions}/${name})
  endif()
  add_test(NAME fuzz_replay_${name} COMMAND fuzz_replay_${name} ${_dirs})
  set_tests_properties(fuzz_replay_${name} PROPERTIES TIMEOUT 120 LABELS "fuzz-replay"
                       ENVIRONMENT "TROCAR_FUZZ_ALLOW=${_fuzz_allow}")
endfunction()

trocar_add_fuzzer(trajectory SOURCES fuzz_trajectory.cpp DEPS trocar::trajectory)
trocar_add_fuzzer(supervisor SOURCES fuzz_supervisor.cpp DEPS trocar::safety)
trocar_add_fuzzer(can_frames SOURCES fuzz_can_frames.cpp DEPS trocar::canopen trocar::socketcan)
trocar_add_fuzzer(weights SOURCES fuzz_weights.cpp DEPS trocar::control)
trocar_add_fuzzer(daemon_config SOURCES fuzz_daemon_config.cpp DEPS trocar::app trocar::config)
trocar_add_fuzzer(plant_config SOURCES fuzz_plant_config.cpp DEPS trocar::plant)
trocar_add_fuzzer(dds_sample SOURCES fuzz_dds_sample.cpp DEPS trocar::dds trocar::trajectory)
# trocarctl's trajectory files (its reader lives in the trocar::ctl library).
if(TARGET trocar_ctl)
  trocar_add_fuzzer(trajectory_file SOURCES fuzz_trajectory_file.cpp
    DEPS trocar::ctl trocar::app trocar::config trocar::dds trocar::trajectory)
endif()
# A console's stream and moves: the gate, the RT follower (its allocations counted) and plan_move.
trocar_add_fuzzer(stream SOURCES fuzz_stream.cpp
  DEPS trocar::stream trocar::dds trocar::trajectory trocar::test_alloc)
