#!/usr/bin/env bash
# Builds trocar and runs every test suite: unit, integration (real processes, DDS on loopback),
# packaging, the CAN HIL under qemu, then the sanitizer builds (ASan+UBSan, TSan) and the fuzzers
# (tools/sanitize.sh). This is what CI runs.
# Usage: tools/test.sh   (installs missing Debian packages first; needs root or sudo for that)
# Environment: TROCAR_JOBS (parallel jobs), TROCAR_FUZZ_SECONDS (per fuzz target, default 20 here),
#   TROCAR_SANITIZE_STAGES ("asan tsan fuzz" by default; "none" to skip them).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
bash tools/bootstrap.sh
build=${TROCAR_BUILD_DIR:-build}
jobs=${TROCAR_JOBS:-$(nproc)}
start=$(date +%s)
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DTROCAR_WERROR=ON >/dev/null
cmake --build "$build" -j"$jobs"
stages=${TROCAR_SANITIZE_STAGES:-asan tsan fuzz}
prebuild_pid=""
if [ "$stages" != "none" ]; then
  # The sanitizer builds need nothing of the main suites, which leave about two thirds of the CPU
  # idle (their daemons' 1 kHz loops mostly wait): the builds run beside them under SCHED_IDLE,
  # which gets only the CPU time no test wants, and go on at full speed once the suites are done.
  # The test phase below waits for each build's status.
  for s in $stages; do rm -f "$here/build-$s/sanitize-build.status"; done
  prebuild_log="$build/sanitize-build-phase.log"
  # shellcheck disable=SC2086  # the stages are words
  TROCAR_SANITIZE_PHASE=build TROCAR_BUILD_ROOT="$here" TROCAR_JOBS="$jobs" \
    setsid chrt --idle 0 bash tools/sanitize.sh $stages > "$prebuild_log" 2>&1 &
  prebuild_pid=$!
  # setsid made it a process group of its own: stopped with everything it started if this exits.
  trap '[ -n "$prebuild_pid" ] && kill -TERM -- -"$prebuild_pid" 2> /dev/null' EXIT
  # The qemu HIL guest needs both cores (TCG; beside this build its daemon's 4 ms SYNC stretched
  # to 4.7 ms on average and the suite took 295 s instead of 123): tests/hil/run-in-qemu.sh stops
  # the group while the guest runs.
  export TROCAR_PAUSE_PGID=$prebuild_pid
  echo "test.sh: sanitizer builds ($stages) started beside the main suites (SCHED_IDLE), log $prebuild_log"
fi
log="$build/ctest-main.log"
set +e
# shellcheck disable=SC2086  # TROCAR_CTEST_ARGS are words
ctest --test-dir "$build" --output-on-failure -j"$jobs" ${TROCAR_CTEST_ARGS:-} 2>&1 | tee "$log"
rc=${PIPESTATUS[0]}
# A HIL runner killed on its timeout could not continue the build phase: continue it here.
[ -n "$prebuild_pid" ] && kill -CONT -- -"$prebuild_pid" 2> /dev/null
set -e
if [ "$rc" -ne 0 ]; then
  # A CI machine is gone afterwards and shows only the end of this output: repeat here what each
  # failing test said (gtest assertions, sanitizer reports, the HIL runner's verdict), bounded.
  echo "test.sh: main suites failed (ctest exit $rc); what the failing tests printed (at most 120 lines):"
  grep -E -A8 ": Failure$|^==[0-9]+==ERROR|runtime error:|\[  FAILED  \]|hil: FAIL|FAILED:" "$log" |
    head -120 | sed 's/^/    /'
  grep -E "^[[:space:]]+[0-9]+ - " "$log" || true
  exit "$rc"
fi
echo "test.sh: main suites done in $(( $(date +%s) - start )) s"

if [ "$stages" != "none" ]; then
  set +e
  # shellcheck disable=SC2086  # the stages are words
  TROCAR_SANITIZE_PHASE=test TROCAR_FUZZ_SECONDS=${TROCAR_FUZZ_SECONDS:-20} \
    TROCAR_BUILD_ROOT="$here" TROCAR_JOBS="$jobs" bash tools/sanitize.sh $stages
  rc=$?
  wait "$prebuild_pid"
  build_rc=$?
  prebuild_pid=""
  set -e
  if [ "$build_rc" -ne 0 ]; then
    echo "test.sh: the sanitizer build phase failed (exit $build_rc); its end:"
    tail -40 "$prebuild_log" | sed 's/^/    /'
  fi
  [ "$rc" -eq 0 ] && [ "$build_rc" -eq 0 ] || exit 1
fi
echo "test.sh: everything done in $(( $(date +%s) - start )) s"
