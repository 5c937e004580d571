#!/usr/bin/env bash
# The main job over real DDS on loopback (issue 5): starts trocard on the simulated plant (the
# shipped sim config) in the background, waits until it answers, runs the paper's comparison with
# trocarctl (enable; PD and adaptive; smoothed sawtooth and square on joints 10-11; telemetry
# recorded; motor-side, link-side and tool-tip figures side by side, beside the paper's Table 2;
# plots), then a short teleoperation run (trocarctl servo: a console streaming servo_jp), stops
# trocard with SIGTERM and checks its controlled stop (exit 0).
#
# Usage: tools/main-job.sh [OUT_DIR]          (default: paper-run-dds)
# Environment: TROCAR_BUILD (default: build), TROCAR_DOMAIN (default: 0), TROCAR_ARM (arm0).
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${TROCAR_BUILD:-$root/build}"
domain="${TROCAR_DOMAIN:-0}"
arm="${TROCAR_ARM:-arm0}"
out="${1:-paper-run-dds}"
trocard="$build/bin/trocard"
trocarctl="$build/bin/trocarctl"
config="$root/tools/config/cyclonedds-loopback.xml"
for exe in "$trocard" "$trocarctl"; do
  [[ -x "$exe" ]] || { echo "main-job: $exe not built (cmake --build $build --target trocard trocarctl)" >&2; exit 2; }
done
command -v gnuplot >/dev/null || { echo "main-job: gnuplot is needed for the plots" >&2; exit 2; }

# Every DDS participant of the job on the project's loopback-only config.
export CYCLONEDDS_URI="file://$config"
mkdir -p "$out"
ctl=("$trocarctl" --arm "$arm" --domain "$domain" --dds-config "$config")

# --dds-reliable-telemetry: a `trocarctl record` beside the demo records every tick.
"$trocard" --config "$root/daemon/app/config/trocard-sim.yaml" --arm-id "$arm" \
  --dds-domain "$domain" --dds-reliable-telemetry >"$out/trocard.log" 2>&1 &
daemon=$!
cleanup() { if kill -0 "$daemon" 2>/dev/null; then kill -KILL "$daemon" 2>/dev/null || true; fi; }
trap cleanup EXIT

echo "main-job: trocard (pid $daemon, arm $arm, domain $domain, loopback) starting; log $out/trocard.log"
if ! "${ctl[@]}" --timeout 20 status >/dev/null; then
  echo "main-job: trocard did not answer within 20 s" >&2
  tail -20 "$out/trocard.log" >&2
  exit 3
fi

set +e
"${ctl[@]}" --timeout 10 run-paper --out-dir "$out" | tee "$out/results.md"
job=${PIPESTATUS[0]}
if [[ $job -eq 0 ]]; then
  # Then a short teleoperation run: a surgeon's console (synthetic hand, 500 Hz, ±1 ms jitter,
  # 2 % of the samples dropped) streaming servo_jp, clutched on the arm's set point.
  echo
  echo "## Teleoperation: servo_jp at 500 Hz, ±1 ms jitter, 2 % dropped (trocarctl servo)"
  echo
  "${ctl[@]}" --timeout 10 servo --enable --rate 500 --jitter-ms 1 --drop 0.02 --duration 3 \
    --out "$out/teleop.csv" | tee "$out/teleop.txt"
  job=${PIPESTATUS[0]}
  cat "$out/teleop.txt" >>"$out/results.md"
fi
set -e

kill -TERM "$daemon"
set +e
wait "$daemon"
daemon_rc=$?
set -e
trap - EXIT
if [[ $daemon_rc -ne 0 ]]; then
  echo "main-job: trocard exited $daemon_rc after SIGTERM (expected 0); log $out/trocard.log" >&2
  exit 1
fi
echo "main-job: trocard stopped cleanly (exit 0); table in $out/results.md, plots in $out/"
exit "$job"
