#!/usr/bin/env bash
# Sanitizer and fuzzing run of trocar. Three stages, each in its own build folder:
#   asan  build-asan/: the whole project with -DTROCAR_SANITIZE=address,undefined (GCC), every unit
#         and integration test under ctest (exclusions below, each printed with its reason).
#   tsan  build-tsan/: -DTROCAR_SANITIZE=thread (GCC), the tests that run threads (the RT/non-RT
#         handoff: rings, RT thread, control loop, DDS, the trocard process).
#   fuzz  build-fuzz/: clang with libFuzzer + ASan + UBSan (-DTROCAR_FUZZ=ON), every fuzz target
#         for TROCAR_FUZZ_SECONDS on a scratch copy of its committed corpus.
# Any test failure, sanitizer report (halt_on_error, -fno-sanitize-recover=all), crash, leak,
# timeout, out-of-memory or invariant failure fails the run. Ends with "sanitize: N passed, M
# failed" and exits non-zero if M > 0.
#
# Usage: tools/sanitize.sh [asan] [tsan] [fuzz]      (default: all three)
# Environment:
#   TROCAR_FUZZ_SECONDS   seconds per fuzz target (default 60; CI may use less)
#   TROCAR_JOBS           parallel build jobs and concurrent fuzzers (default: nproc, at most 2)
#   TROCAR_BUILD_ROOT     where build-asan/ build-tsan/ build-fuzz/ go (default: the repo's parent)
#   TROCAR_SANITIZE_SKIP_DIRS  component folders left out of the builds (default below)
#   TROCAR_FUZZ_ALLOW     open findings to tolerate (default: tests/fuzz/findings/OPEN)
#   TROCAR_SANITIZE_PHASE all (default): each stage builds, then runs its tests. build: only the
#                         builds, each ending in <dir>/sanitize-build.status (ok or failed). test:
#                         only the tests, each stage first waiting (at most TROCAR_SANITIZE_WAIT s,
#                         default 3600) for the status a concurrent build phase writes. tools/test.sh
#                         runs the build phase beside the main suites and the test phase after.
set -uo pipefail
phase=${TROCAR_SANITIZE_PHASE:-all}
case "$phase" in all | build | test) ;; *) echo "TROCAR_SANITIZE_PHASE: '$phase' is not all, build or test" >&2; exit 2 ;; esac
wait_limit=${TROCAR_SANITIZE_WAIT:-3600}
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here" || exit 2

stages=("$@")
[ ${#stages[@]} -eq 0 ] && stages=(asan tsan fuzz)
fuzz_seconds=${TROCAR_FUZZ_SECONDS:-60}
nproc_=$(nproc)
jobs=${TROCAR_JOBS:-$((nproc_ < 2 ? nproc_ : 2))}
root=${TROCAR_BUILD_ROOT:-$(dirname "$here")}
# hil: the qemu HIL runner (needs the plain build, see below); packaging: .deb checks, not code
# tests; bench, perf: benchmark tools, no tests (and TROCAR_BUILD_BENCHMARKS=OFF); integration:
# its tests are left out of the asan run (below) and tsan and fuzz build named targets only;
# style: clang-format over the tree, not code (the plain build runs it).
skip_dirs=${TROCAR_SANITIZE_SKIP_DIRS:-hil;packaging;bench;perf;integration;style}

passed=0
failed=0
failures=()
start_all=$(date +%s)
details=$(mktemp /tmp/trocar-sanitize-details.XXXXXX)
trap 'rm -f "$details"' EXIT

note() { printf '\n=== sanitize: %s\n' "$*"; }
pass() { passed=$((passed + ${2:-1})); }
fail() { failed=$((failed + ${2:-1})); failures+=("$1"); printf 'sanitize: FAILED: %s\n' "$1"; }

# Sanitizer reports must fail: stop at the first report, with stacks.
export ASAN_OPTIONS="halt_on_error=1:abort_on_error=1:detect_leaks=1:strict_string_checks=1:check_initialization_order=1:detect_stack_use_after_return=1"
export UBSAN_OPTIONS="halt_on_error=1:abort_on_error=1:print_stacktrace=1"
export LSAN_OPTIONS="suppressions=$here/tests/fuzz/lsan.supp:print_suppressions=0"
export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 abort_on_error=1 suppressions=$here/tests/fuzz/tsan.supp"

# configure <dir> <description> <cmake args...>; builds with -j$jobs. 0 on success.
configure_and_build() {
  local dir=$1 what=$2
  shift 2
  local targets=()
  while [ $# -gt 0 ] && [ "$1" != "--" ]; do targets+=("$1"); shift; done
  [ "${1:-}" = "--" ] && shift
  note "$what: configure $dir"
  mkdir -p "$dir"
  # -g1: function names and line tables, all a sanitizer report or a fuzzer's crash needs; the
  # full -g made the builds (CI's longest part) ≈ 30 % slower and their objects 4x bigger.
  if ! cmake -S "$here" -B "$dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1" \
      -DTROCAR_BUILD_BENCHMARKS=OFF -DTROCAR_WERROR=ON -DTROCAR_SKIP_DIRS="$skip_dirs" \
      "$@" > "$dir/sanitize-configure.log" 2>&1; then
    tail -30 "$dir/sanitize-configure.log"
    return 1
  fi
  note "$what: build (${targets[*]:-all}) -j$jobs"
  local t=()
  for x in "${targets[@]}"; do t+=(--target "$x"); done
  if ! cmake --build "$dir" -j"$jobs" "${t[@]}" > "$dir/sanitize-build.log" 2>&1; then
    grep -E "error|Error" -A3 "$dir/sanitize-build.log" | head -60
    return 1
  fi
}

# build_stage <dir> <what> <targets...> -- <cmake args...>: the stage's build as the phase says.
# all: configure and build. build: the same, then <dir>/sanitize-build.status says ok or failed.
# test: waits for that status (a build phase running beside this one writes it). 0: built.
build_stage() {
  local dir=$1 what=$2
  local status="$dir/sanitize-build.status"
  case "$phase" in
    all)
      configure_and_build "$@"
      ;;
    build)
      rm -f "$status"
      if configure_and_build "$@"; then
        echo ok > "$status"
      else
        echo failed > "$status"
        return 1
      fi
      ;;
    test)
      note "$what: waiting for the build phase's $status"
      local waited=0
      while [ ! -s "$status" ] && [ $waited -lt "$wait_limit" ]; do
        sleep 5
        waited=$((waited + 5))
      done
      if [ "$(cat "$status" 2> /dev/null)" = ok ]; then
        echo "$what: built by the build phase (waited $waited s)"
        return 0
      fi
      if [ -s "$status" ]; then
        echo "$what: the build phase failed; its errors:"
        tail -30 "$dir/sanitize-configure.log" 2> /dev/null
        grep -E "error|Error" -A3 "$dir/sanitize-build.log" 2> /dev/null | head -60
      else
        echo "$what: no build status after $waited s (the build phase did not finish)"
      fi
      return 1
      ;;
  esac
}

# run_ctest <dir> <stage> <ctest args...>: counts the tests that passed and failed.
run_ctest() {
  local dir=$1 stage=$2
  shift 2
  local log="$dir/sanitize-ctest.log"
  ctest --test-dir "$dir" --output-on-failure --no-tests=error -j"$jobs" "$@" > "$log" 2>&1
  local rc=$?
  grep -E "Test +#|tests passed|\*\*\*" "$log" | tail -60
  local total failed_n
  total=$(sed -nE 's/.*tests failed out of ([0-9]+).*/\1/p' "$log" | tail -1)
  failed_n=$(sed -nE 's/.* ([0-9]+) tests failed out of.*/\1/p' "$log" | tail -1)
  if [ -z "$total" ]; then
    fail "$stage: ctest did not run (see $log)"
    return
  fi
  pass "$stage" $((total - failed_n))
  if [ "$failed_n" -gt 0 ] || [ $rc -ne 0 ]; then
    while read -r name; do fail "$stage: $name"; done < <(sed -nE 's/^[[:space:]]*[0-9]+ - ([^ ]+) .*/\1/p' "$log")
    [ "$failed_n" -gt 0 ] || fail "$stage: ctest exit $rc (see $log)"
    # The log stays on the machine that ran it (a CI machine is gone afterwards): keep what each
    # failure said (gtest assertions, sanitizer reports), bounded, for the summary at the end.
    {
      echo "  $stage: what the failing tests printed (at most 80 lines; all of it in $log):"
      grep -E -A8 ": Failure$|^==[0-9]+==ERROR|runtime error:|WARNING: ThreadSanitizer|\[  FAILED  \]" \
        "$log" | head -80 | sed 's/^/    /'
    } >> "$details"
  fi
}

# ---------------------------------------------------------------------------------------------
stage_asan() {
  local dir="$root/build-asan"
  # GCC 12 reports -Wmaybe-uninitialized false positives inside libstdc++ (<regex>,
  # std::function) once -fsanitize=address changes inlining; they are not in trocar's code.
  if ! build_stage "$dir" "asan" -- -DTROCAR_SANITIZE=address,undefined \
      -DCMAKE_CXX_FLAGS="-Wno-maybe-uninitialized"; then
    fail "asan: build"
    return
  fi
  [ "$phase" = build ] && return
  note "asan: ctest, excluded (each with its reason):"
  echo "  label hil/qemu: the qemu HIL guest runs the plain build's binaries, not instrumented ones"
  echo "  label packaging: .deb checks, not code tests"
  echo "  folders integration, style: not built here (TROCAR_SANITIZE_SKIP_DIRS; see above)"
  echo "  label integration, security_e2e_test: separate trocard processes on a real 1 ms loop; under"
  echo "    ASan (2-3x slower) the loop overruns and the supervisor faults (max_consecutive_overruns),"
  echo "    which is timing, not memory; they run in the plain build and trocard runs under TSan"
  echo "  rt_test: run below without RtThreadTest.PrefaultsHeap/ApplyReports… (ASan's allocator"
  echo "    has no mallopt(), so heap prefault reports 'not permitted' by design)"
  echo "  plant_tests: run below without the two 10-simulated-second energy-drift cases (numerics:"
  echo "    the same step code the other cases run under ASan, 10^5 times over; > 90 % of the"
  echo "    suite's ASan time, ≈ 500 s)"
  echo "  tick_cost_test: it counts the tick's instructions by single-stepping it, and under ASan"
  echo "    it would count ASan's instrumentation (and time out, ≈ 240 s); the plain build runs it"
  run_ctest "$dir" asan -LE "hil|qemu|packaging|integration" \
    -E "^(security_e2e_test|rt_test|plant_tests|tick_cost_test)$"
  filtered_gtest asan "$dir" rt_test \
    -RtThreadTest.PrefaultsHeap:RtThreadTest.ApplyReportsEachSettingAndDescribesRefusals
  filtered_gtest asan "$dir" plant_tests \
    -PlantEnergyTest.EnergyDriftsLessThan1e6OverTenSecondsForAllElevenBodies:PlantEnergyTest.EnergyDriftsLessThan1e6OverTenSecondsForTheEightActiveJoints
}

# One GoogleTest binary of a sanitizer build with a --gtest_filter (the reasons are printed above).
filtered_gtest() {
  local stage=$1 dir=$2 name=$3 filter=$4
  note "$stage: $name --gtest_filter=$filter"
  if "$dir/bin/$name" --gtest_color=no --gtest_filter="$filter" \
      > "$dir/sanitize-$name.log" 2>&1; then
    pass "$stage"
    echo "$name (filtered): $(grep -E '^\[  PASSED  \]' "$dir/sanitize-$name.log")"
  else
    tail -30 "$dir/sanitize-$name.log"
    fail "$stage: $name (filtered; log $dir/sanitize-$name.log)"
  fi
}

stage_tsan() {
  local dir="$root/build-tsan"
  # The tests whose code runs several threads: wait-free rings and triple buffer under two-thread
  # stress (rt_concurrency_test), the RT thread (rt_test), the control loop on its RT thread with
  # the non-RT side draining telemetry and handing over trajectories (runtime_loop_test), Cyclone
  # DDS's threads and the conversions around them (dds_test), and the whole trocard process with
  # its RT thread, DDS and sd_notify (trocard_process_test, trocard itself built with TSan).
  local tests=(rt_concurrency_test rt_test runtime_loop_test dds_test trocard_process_test)
  if ! build_stage "$dir" "tsan" "${tests[@]}" trocard dds_test_peer -- \
      -DTROCAR_SANITIZE=thread -DCMAKE_CXX_FLAGS="-Wno-maybe-uninitialized"; then
    fail "tsan: build"
    return
  fi
  [ "$phase" = build ] && return
  local regex
  regex="^($(IFS='|'; echo "${tests[*]}"))\$"
  note "tsan: ctest -R '$regex'"
  run_ctest "$dir" tsan -R "$regex"
}

stage_fuzz() {
  local dir="$root/build-fuzz"
  if ! command -v clang++ > /dev/null; then
    fail "fuzz: clang++ not found (apt-get install clang)"
    return
  fi
  local targets=()
  for d in "$here"/tests/fuzz/corpus/*/; do targets+=("$(basename "$d")"); done
  local bins=()
  for t in "${targets[@]}"; do bins+=("fuzz_$t"); done
  # -fsanitize=fuzzer-no-link: the libraries get coverage instrumentation too.
  if ! CC=clang CXX=clang++ build_stage "$dir" "fuzz" "${bins[@]}" -- \
      -DTROCAR_SANITIZE=address,undefined,fuzzer-no-link -DTROCAR_FUZZ=ON; then
    fail "fuzz: build"
    return
  fi
  [ "$phase" = build ] && return
  local allow=${TROCAR_FUZZ_ALLOW-$(grep -vE '^\s*(#|$)' "$here/tests/fuzz/findings/OPEN" 2>/dev/null |
                                     awk '{print $1}' | paste -sd, -)}
  export TROCAR_FUZZ_ALLOW="$allow"
  note "fuzz: ${#targets[@]} targets × ${fuzz_seconds} s, $jobs at a time; tolerated open findings: ${allow:-none} (tests/fuzz/findings/OPEN)"
  local work="$dir/fuzz-work" art="$dir/fuzz-artifacts"
  rm -rf "$work" "$art"
  mkdir -p "$work" "$art"
  local running=0 pids=() names=()
  for t in "${targets[@]}"; do
    mkdir -p "$work/$t"
    local dict=()
    [ -f "$here/tests/fuzz/$t.dict" ] && dict=(-dict="$here/tests/fuzz/$t.dict")
    # New units go to the scratch folder (first argument); the committed corpus stays as is.
    "$dir/bin/fuzz_$t" -max_total_time="$fuzz_seconds" -timeout=25 -rss_limit_mb=2048 \
        -print_final_stats=1 -artifact_prefix="$art/$t-" "${dict[@]}" \
        "$work/$t" "$here/tests/fuzz/corpus/$t" > "$work/$t.log" 2>&1 &
    pids+=($!)
    names+=("$t")
    running=$((running + 1))
    if [ $running -ge "$jobs" ]; then
      wait_fuzzer "${pids[0]}" "${names[0]}" "$work"
      pids=("${pids[@]:1}")
      names=("${names[@]:1}")
      running=$((running - 1))
    fi
  done
  while [ ${#pids[@]} -gt 0 ]; do
    wait_fuzzer "${pids[0]}" "${names[0]}" "$work"
    pids=("${pids[@]:1}")
    names=("${names[@]:1}")
  done
}

wait_fuzzer() {
  local pid=$1 t=$2 work=$3
  wait "$pid"
  local rc=$?
  local runs
  runs=$(sed -nE 's/^stat::number_of_executed_units: *([0-9]+)/\1/p' "$work/$t.log")
  if [ $rc -eq 0 ]; then
    printf 'fuzz_%-16s ok    %9s runs, corpus %s → %s files\n' "$t" "${runs:-?}" \
      "$(find "$here/tests/fuzz/corpus/$t" -type f | wc -l)" "$(find "$work/$t" -type f | wc -l)"
    pass "fuzz"
  else
    printf 'fuzz_%-16s FAIL  (exit %d)\n' "$t" $rc
    grep -E "invariant failed|ERROR: |SUMMARY|Test unit written|runtime error" "$work/$t.log" | head -8
    fail "fuzz: fuzz_$t (log $work/$t.log)"
  fi
}

for s in "${stages[@]}"; do
  case "$s" in
    asan) t0=$(date +%s); stage_asan; echo "asan stage: $(( $(date +%s) - t0 )) s" ;;
    tsan) t0=$(date +%s); stage_tsan; echo "tsan stage: $(( $(date +%s) - t0 )) s" ;;
    fuzz) t0=$(date +%s); stage_fuzz; echo "fuzz stage: $(( $(date +%s) - t0 )) s" ;;
    *) echo "usage: tools/sanitize.sh [asan] [tsan] [fuzz]" >&2; exit 2 ;;
  esac
done

echo
echo "sanitize: total $(( $(date +%s) - start_all )) s"
[ -s "$details" ] && cat "$details"
for f in "${failures[@]}"; do echo "  failed: $f"; done
echo "sanitize: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
