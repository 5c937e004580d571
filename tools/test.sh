#!/usr/bin/env bash
# Builds trocar and runs every test suite (unit, integration, HIL under qemu).
# Usage: tools/test.sh   (installs missing Debian packages first; needs root or sudo for that)
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
bash tools/bootstrap.sh
build=${TROCAR_BUILD_DIR:-build}
jobs=${TROCAR_JOBS:-$(nproc)}
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DTROCAR_WERROR=ON >/dev/null
cmake --build "$build" -j"$jobs"
ctest --test-dir "$build" --output-on-failure -j"$jobs" ${TROCAR_CTEST_ARGS:-}
