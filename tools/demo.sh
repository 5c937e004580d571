#!/usr/bin/env bash
# The main job: builds trocar, starts the daemon trocard on the simulated arm, and drives it over
# real DDS on loopback with trocarctl — the paper's smoothed sawtooth and square references on
# joints 10-11, in PD and in adaptive (PD + DRNN) mode — then prints the RMSE table beside the
# paper's Table 2, writes the plots and stops the daemon cleanly (tools/main-job.sh).
# Usage: tools/demo.sh [OUT_DIR]   (default: paper-run-dds)
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
bash tools/bootstrap.sh >&2
build=${TROCAR_BUILD_DIR:-build}
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j"$(nproc)" --target trocard trocarctl >&2
TROCAR_BUILD="$here/$build" exec tools/main-job.sh "$@"
