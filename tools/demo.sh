#!/usr/bin/env bash
# Builds trocar and runs its main job, printing the tracking result.
# Usage: tools/demo.sh [options of the main job]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
bash tools/bootstrap.sh >&2
build=${TROCAR_BUILD_DIR:-build}
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j"$(nproc)" --target trocar-demo >&2
exec "$build/bin/trocar-demo" "$@"
