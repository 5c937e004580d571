#!/usr/bin/env bash
# Builds trocar and runs every test suite: unit, integration (real processes, DDS on loopback),
# packaging, the CAN HIL under qemu, then the sanitizer builds' tests (ASan+UBSan, TSan) and the
# fuzzers (tools/sanitize.sh); those builds run in the background, in the idle scheduling class,
# while the main suites run (below). This is what CI runs.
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
builder=""
if [ "$stages" != "none" ]; then
  # The sanitizer builds (CPU-bound, ≈ half of this script's time when they ran after the main
  # suites) start now in the background, in the idle scheduling class (SCHED_IDLE, idle I/O):
  # they take only the CPU the main suites leave unused (most of their time is waiting: DDS
  # discovery, serial timing tests, the qemu guest's one vCPU busy) and a waking test always
  # preempts them, so no test sees a busier machine than one beside an idle-class job. Once the
  # main suites end they have the machine; each stage's tests start when its build is done.
  idle=(nice -n 19)
  if chrt -i 0 true 2>/dev/null; then idle=(chrt -i 0); fi
  if command -v ionice >/dev/null && ionice -c 3 true 2>/dev/null; then
    idle=(ionice -c 3 "${idle[@]}")
  fi
  for s in $stages; do rm -f "$here/build-$s/.sanitize-built"; done
  echo "test.sh: sanitizer builds ($stages) in the background under '${idle[*]}'," \
    "log $build/sanitize-background-build.log"
  set -m  # its own process group, so that stopping it stops its compilers too
  # shellcheck disable=SC2086  # the stages are words
  TROCAR_SANITIZE_MODE=build TROCAR_BUILD_ROOT="$here" TROCAR_JOBS="$jobs" \
    "${idle[@]}" bash tools/sanitize.sh $stages > "$build/sanitize-background-build.log" 2>&1 &
  builder=$!
  set +m
  trap '[ -n "$builder" ] && kill -- -"$builder" 2>/dev/null; true' EXIT
fi

log="$build/ctest-main.log"
set +e
# shellcheck disable=SC2086  # TROCAR_CTEST_ARGS are words
ctest --test-dir "$build" --output-on-failure -j"$jobs" ${TROCAR_CTEST_ARGS:-} 2>&1 | tee "$log"
rc=${PIPESTATUS[0]}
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
  TROCAR_SANITIZE_MODE=test TROCAR_SANITIZE_BUILDER_PID="$builder" \
    TROCAR_FUZZ_SECONDS=${TROCAR_FUZZ_SECONDS:-20} TROCAR_BUILD_ROOT="$here" TROCAR_JOBS="$jobs" \
    bash tools/sanitize.sh $stages
  rc=$?
  wait "$builder"
  builder=""
  set -e
  echo "test.sh: the background sanitizer builds' log: $build/sanitize-background-build.log"
  grep -E "^(asan|tsan|fuzz) build: " "$build/sanitize-background-build.log" || true
  [ "$rc" -eq 0 ] || exit "$rc"
fi
echo "test.sh: everything done in $(( $(date +%s) - start )) s"
