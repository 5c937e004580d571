#!/usr/bin/env bash
# trocar-bench replay end to end: a run recorded from a real trocard (simulated arm, loopback DDS)
# by the real trocar-record while a client (replay_client) commands it, then replayed.
#
#   replay_e2e.sh CASE RECORD_DOMAIN REPLAY_DOMAIN
#   CASE: match | worse_gains | bad_input
#
# Environment: TROCARD, REPLAY_CLIENT, TROCAR_RECORD, TROCAR_BENCH (binaries), SIM_CONFIG (2 joints).
# Budgets are in ticks (the recording's span, the bench's margin), never in wall-clock speed; the
# cases pass beside two CPU hogs (HOGS=2, the default).
set -euo pipefail
case_name=$1
domain=$2
replay_domain=$3
arm="rp$$"
work=$(mktemp -d "${TMPDIR:-/tmp}/trocar-replay-${case_name}.XXXXXX")
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*" >&2
  for f in "$work"/*.log; do [[ -f $f ]] && { echo "--- $f" >&2; tail -30 "$f" >&2; }; done
  exit 1
}
hogs() {
  for _ in $(seq "${HOGS:-2}"); do
    sh -c 'while :; do :; done' &
    pids+=("$!")
  done
}

# The recording: trocar-record first (it gets every tick from 1), then trocard for a fixed number
# of seconds; replay_client enables, sends a sine on both joints, moves joint_10, sends a
# trajectory naming a joint the arm does not have (rejected) and holds, each after the last's outcome.
record() {
  local out=$1 seconds=$2
  "$TROCAR_RECORD" --domain "$domain" --arm "$arm" -o "$out" \
    >"$work/record.log" 2>&1 &
  rec_pid=$!
  pids+=("$rec_pid")
  for _ in $(seq 100); do
    grep -q "^recording" "$work/record.log" 2>/dev/null && break
    sleep 0.05
  done
  grep -q "^recording" "$work/record.log" || fail "trocar-record did not start"
  "$TROCARD" --config "$SIM_CONFIG" --arm-id "$arm" --dds-domain "$domain" \
    --dds-reliable-telemetry --duration "$seconds" >"$work/trocard.log" 2>&1 &
  trocard_pid=$!
  pids+=("$trocard_pid")
  "$REPLAY_CLIENT" "$domain" "$arm" >"$work/ctl.log" 2>&1 || fail "the client"
  wait "$trocard_pid" || fail "trocard failed"
  sleep 0.5
  kill -TERM "$rec_pid"
  wait "$rec_pid" || fail "trocar-record exited $? (0: nothing lost)"
  cat "$work/ctl.log"
}
replay() {
  rc=0
  "$TROCAR_BENCH" replay --domain "$replay_domain" --trocard "$TROCARD" "$@" \
    >"$work/replay.out" 2>"$work/replay.err" || rc=$?
  cat "$work/replay.out"
  cat "$work/replay.err" >&2
}

case $case_name in
  match)
    record "$work/run.mcap" 6
    hogs
    sum=$(sha256sum <"$work/run.mcap")
    replay "$work/run.mcap" --out "$work/ticks.csv"
    [[ $rc -eq 0 ]] || fail "replay of an unchanged run: exit $rc, want 0"
    [[ $(sha256sum <"$work/run.mcap") == "$sum" ]] || fail "the replay changed its input"
    # Every request of the run was answered in both runs, with the same outcome.
    for id in SUCCEEDED REJECTED; do
      grep -Eq "^\| trajectory \| [^|]+ \| $id[^|]* \| $id[^|]* \| match \|" "$work/replay.out" ||
        fail "no matched $id trajectory in the report"
    done
    n=$(grep -c "| match |" "$work/replay.out")
    [[ $n -ge 5 ]] || fail "$n requests matched, want >= 5 (enable, 2 trajectories, move, hold)"
    # Both joints were compared over the ticks the recorded daemon ran (counted in ticks, not
    # seconds: a loaded machine makes the loop skip periods after an overrun), less at most the
    # 500 first ones the replay's own telemetry reader may miss while it matches the fresh daemon
    # (volatile samples written before that are not its to have).
    ran=$(grep -o "stopped after [0-9]* ticks" "$work/trocard.log" | grep -o "[0-9]*")
    [[ -n $ran && $ran -gt 1000 ]] || fail "the recorded trocard ran '$ran' ticks"
    for j in joint_10 joint_11; do
      t=$(grep "^| $j |" "$work/replay.out" | awk -F'|' '{gsub(/ /,"",$3); print $3}')
      [[ $t -le $ran && $t -ge $((ran - 500)) ]] ||
        fail "$j compared over $t ticks, the recording has $ran"
    done
    lines=$(wc -l <"$work/ticks.csv")
    [[ $lines -ge $((ran - 500)) ]] || fail "the CSV has $lines lines for $ran ticks"
    ;;
  worse_gains)
    record "$work/run.mcap" 6
    hogs
    # The same commands against a controller with 10x lower gains and no network (PD): the
    # recorded run's adaptive law would learn most of a gain drop back within the run.
    awk '/^ *k[pd]:/ { sub(/k[pd]: .*/, substr($1, 1, 2) ": " $2 / 10) }
         /^mode:/ { $0 = "mode: pd" } { print }' "$SIM_CONFIG" >"$work/soft.yaml"
    grep -q "kp: 12$" "$work/soft.yaml" && grep -q "^mode: pd$" "$work/soft.yaml" ||
      fail "soft config: gains not scaled"
    replay "$work/run.mcap" --config "$work/soft.yaml"
    [[ $rc -eq 1 ]] || fail "replay with kp/10: exit $rc, want 1"
    grep -q "joint joint_10: RMS position error" "$work/replay.err" ||
      fail "the joint that differs is not named"
    ;;
  bad_input)
    record "$work/run.mcap" 3
    size=$(stat -c %s "$work/run.mcap")
    expect_bad() {
      local what=$1 file=$2 pattern=$3
      shift 3
      local sum
      sum=$(sha256sum <"$file")
      replay "$file" "$@"
      [[ $rc -eq 2 ]] || fail "$what: exit $rc, want 2"
      grep -Eq "$pattern" "$work/replay.err" || fail "$what: stderr does not say '$pattern'"
      [[ $(sha256sum <"$file") == "$sum" ]] || fail "$what: the input was modified"
      echo "$what: ok"
    }
    # Cut inside the data (the middle of the file: inside a chunk).
    head -c $((size / 2)) "$work/run.mcap" >"$work/cut.mcap"
    expect_bad "cut in a chunk" "$work/cut.mcap" \
      "cut.mcap: truncated at offset [0-9]+ .*trocar-record --recover"
    # Cut in the summary: everything but the last 10 bytes.
    head -c $((size - 10)) "$work/run.mcap" >"$work/cut_summary.mcap"
    expect_bad "cut in the summary" "$work/cut_summary.mcap" \
      "cut_summary.mcap: truncated at offset .*no Footer.*trocar-record --recover"
    # One byte flipped in the middle of the second chunk's compressed records: the records are
    # walked from the Header (opcode 1 byte, length 8 bytes little-endian) to that Chunk.
    cp "$work/run.mcap" "$work/flip.mcap"
    u64() { od -An -tu8 -j "$1" -N8 "$work/run.mcap" | tr -d ' '; }
    pos=8 chunks=0 at=0
    while [[ $pos -lt $size ]]; do
      op=$(od -An -tu1 -j "$pos" -N1 "$work/run.mcap" | tr -d ' ')
      len=$(u64 $((pos + 1)))
      if [[ $op -eq 6 ]] && ((++chunks == 2)); then
        # Chunk: 3 u64 times/sizes, u32 CRC, "zstd" (u32 length + 4), u64 records length.
        at=$((pos + 9 + 8 * 3 + 4 + 8 + 8 + len / 2))
        break
      fi
      pos=$((pos + 9 + len))
    done
    [[ $at -gt 0 ]] || fail "the recording has fewer than 2 chunks"
    orig=$(od -An -tu1 -j "$at" -N1 "$work/flip.mcap" | tr -d ' ')
    printf "\\$(printf '%03o' $(((orig + 1) % 256)))" |
      dd of="$work/flip.mcap" bs=1 seek="$at" conv=notrunc status=none
    cmp -s "$work/run.mcap" "$work/flip.mcap" && fail "no byte flipped"
    expect_bad "one byte flipped" "$work/flip.mcap" \
      "flip.mcap: record at offset $pos \\(opcode 0x06\\): .*(CRC mismatch|does not decompress)"
    echo "tick,position" >"$work/not.mcap"
    expect_bad "not MCAP" "$work/not.mcap" "not.mcap: not an MCAP file"
    # A whole, valid MCAP file without the daemon's config: recorded with no daemon running.
    "$TROCAR_RECORD" --domain "$domain" --arm "$arm" -o "$work/noconf.mcap" --duration 1 \
      >"$work/record2.log" 2>&1 || true
    [[ -s $work/noconf.mcap ]] || fail "no config-less recording"
    expect_bad "no config metadata" "$work/noconf.mcap" \
      "noconf.mcap: no daemon config in the recording"
    # A hardware recording is replayed only with --sim.
    sed 's/^  backend: sim/  backend: canopen/' "$SIM_CONFIG" >"$work/canopen.yaml"
    expect_bad "canopen backend" "$work/run.mcap" "hal.backend: 'canopen'.*--sim" \
      --config "$work/canopen.yaml"
    ;;
  *)
    fail "unknown case $case_name"
    ;;
esac
echo "PASS: $case_name"
