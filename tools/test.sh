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

stages=${TROCAR_SANITIZE_STAGES:-asan tsan fuzz}
if [ "$stages" != "none" ]; then
  # shellcheck disable=SC2086  # the stages are words
  TROCAR_FUZZ_SECONDS=${TROCAR_FUZZ_SECONDS:-20} TROCAR_BUILD_ROOT="$here" TROCAR_JOBS="$jobs" \
    bash tools/sanitize.sh $stages
fi
echo "test.sh: everything done in $(( $(date +%s) - start )) s"
