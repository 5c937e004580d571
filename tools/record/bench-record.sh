#!/usr/bin/env bash
# Benchmark of trocar-record: the 11-joint simulated arm at 1 kHz (trocard-sim-arm.yaml) with
# both cores busy (two shell loops), recorded for SECONDS; prints samples lost, the recorder's
# CPU (% of one core, from /proc/<pid>/stat over the recording) and the file size per hour.
#
#   tools/record/bench-record.sh BUILD_DIR [SECONDS=60] [DOMAIN=227] [trocar-record options...]
set -euo pipefail
build=$1
seconds=${2:-60}
domain=${3:-227}
shift $(($# < 3 ? $# : 3))
here=$(cd "$(dirname "$0")/../.." && pwd)
config=$here/daemon/app/config/trocard-sim-arm.yaml
work=$(mktemp -d)
pids=()
cleanup() {
  local p
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
for _ in 1 2; do
  sh -c 'while :; do :; done' &
  pids+=("$!")
done
"$build/bin/trocar-record" --domain "$domain" --arm bench -o "$work/run.mcap" "$@" \
  >"$work/record.log" 2>&1 &
rec=$!
pids+=("$rec")
sleep 1
"$build/bin/trocard" --config "$config" --arm-id bench --dds-domain "$domain" \
  --dds-reliable-telemetry --duration $((seconds + 2)) >"$work/trocard.log" 2>&1 &
pids+=("$!")
sleep 1
ticks0=$(awk '{print $14 + $15}' "/proc/$rec/stat")
t0=$(date +%s.%N)
sleep "$seconds"
ticks1=$(awk '{print $14 + $15}' "/proc/$rec/stat")
t1=$(date +%s.%N)
wait "${pids[-1]}" || true
sleep 0.5
kill -TERM "$rec"
rc=0
wait "$rec" || rc=$?
cat "$work/record.log"
hz=$(getconf CLK_TCK)
size=$(stat -c %s "$work/run.mcap")
awk -v a="$ticks0" -v b="$ticks1" -v hz="$hz" -v t0="$t0" -v t1="$t1" -v size="$size" \
  -v s="$seconds" 'BEGIN {
    cpu = (b - a) / hz / (t1 - t0) * 100;
    printf "recorder CPU %.2f %% of one core over %.1f s; file %d bytes (%.1f MB per hour of %d s run+2 s)\n",
      cpu, t1 - t0, size, size / (s + 2) * 3600 / 1e6, s }'
grep -o "stopped after .*" "$work/trocard.log" || true
echo "trocar-record exit $rc"
