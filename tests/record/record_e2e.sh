#!/usr/bin/env bash
# The recorder end to end: a real trocard (simulated arm) on loopback DDS, trocar-record writing
# MCAP, and every file checked by an independent reader (js/check_mcap.mjs on npm @mcap/core).
#
#   record_e2e.sh CASE DOMAIN
#   CASE: lossless | under_load | sigkill_recover | bad_input | trocarctl_mcap | stalled_recorder |
#         ros2_channels | no_daemon_info | late_recorder
#
# Environment: TROCARD, TROCAR_RECORD, TROCARCTL, TROCAR_ROS_TAP (binaries), JS_DIR (the reader's
# folder, npm ci'd),
# SIM_CONFIG (2 joints), ARM_CONFIG (the 11-joint arm).
set -euo pipefail
case_name=$1
domain=$2
arm="rec$$"
work=$(mktemp -d "${TMPDIR:-/tmp}/trocar-record-${case_name}.XXXXXX")
pids=()
mounted=""
cleanup() {
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  [[ -n $mounted ]] && umount "$mounted" 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*" >&2
  for f in "$work"/*.log; do [[ -f $f ]] && { echo "--- $f" >&2; tail -20 "$f" >&2; }; done
  exit 1
}
check() { node "$JS_DIR/check_mcap.mjs" "$@"; }
[[ -d $JS_DIR/node_modules/@mcap/core ]] || fail "the reader is not installed in $JS_DIR (record_js_setup failed?)"

# Starts the recorder in the background and waits until its file exists.
start_recorder() {
  local out=$1
  shift
  "$TROCAR_RECORD" --domain "$domain" --arm "$arm" -o "$out" "$@" >"$work/record.log" 2>&1 &
  rec_pid=$!
  pids+=("$rec_pid")
  for _ in $(seq 100); do
    grep -q "^recording" "$work/record.log" 2>/dev/null && return 0
    kill -0 "$rec_pid" 2>/dev/null || fail "trocar-record exited early: $(cat "$work/record.log")"
    sleep 0.05
  done
  fail "trocar-record did not start"
}
start_trocard() {
  local config=$1 seconds=$2
  "$TROCARD" --config "$config" --arm-id "$arm" --dds-domain "$domain" --dds-reliable-telemetry \
    --duration "$seconds" >"$work/trocard.log" 2>&1 &
  trocard_pid=$!
  pids+=("$trocard_pid")
}
hogs() {
  for _ in 1 2; do
    sh -c 'while :; do :; done' &
    pids+=("$!")
  done
}
json_field() { node -e "const r=JSON.parse(process.argv[1]); console.log(eval('r.'+process.argv[2]))" "$1" "$2"; }

# Waits for trocard's end, then stops the recorder (SIGTERM) and prints its log; its exit code
# is left in rc.
stop_recorder_after_trocard() {
  wait "$trocard_pid" || fail "trocard failed"
  sleep 0.5
  kill -TERM "$rec_pid"
  rc=0
  wait "$rec_pid" || rc=$?
  cat "$work/record.log"
}
# One recording of a whole daemon run: the recorder before trocard, stopped after it.
record_run() {
  local config=$1 seconds=$2 out=$3
  shift 3
  start_recorder "$out" "$@"
  start_trocard "$config" "$seconds"
  stop_recorder_after_trocard
  [[ $rc -eq 0 ]] || fail "trocar-record exited $rc (0: nothing lost)"
}
# Every tick trocard ran ("stopped after N ticks") is in the file, from tick 1 to N.
expect_every_tick() {
  local r=$1 n
  n=$(grep -o "stopped after [0-9]* ticks" "$work/trocard.log" | grep -o "[0-9]*")
  [[ -n $n ]] || fail "trocard did not say how many ticks it ran"
  [[ $(json_field "$r" telemetry.count) == "$n" && $(json_field "$r" telemetry.first) == 1 &&
    $(json_field "$r" telemetry.last) == "$n" ]] ||
    fail "trocard ran $n ticks; the file has $(json_field "$r" telemetry.count) (ticks $(json_field "$r" telemetry.first)..$(json_field "$r" telemetry.last))"
  echo "every one of trocard's $n ticks is in the file"
}

case $case_name in
  lossless)
    record_run "$SIM_CONFIG" 4 "$work/run.mcap" --ros2-telemetry
    # The daemon stopped before the recorder: the last WeightsDigest is the final one.
    r=$(check "$work/run.mcap" --config "$SIM_CONFIG" --expect-lossless --min-ticks 3000 \
      --ros-ns "/$arm" --expect-ros --expect-weights-final) ||
      fail "reader: $r"
    echo "$r"
    expect_every_tick "$r"
    ;;
  under_load)
    hogs
    record_run "$ARM_CONFIG" 5 "$work/run.mcap" --ros2-telemetry
    r=$(check "$work/run.mcap" --config "$ARM_CONFIG" --expect-lossless --min-ticks 4000 \
      --ros-ns "/$arm" --expect-ros --expect-weights-final) ||
      fail "reader: $r"
    echo "$r"
    expect_every_tick "$r"
    ;;
  sigkill_recover)
    start_recorder "$work/cut.mcap" --chunk-period 0.25
    start_trocard "$SIM_CONFIG" 6
    sleep 3
    kill -KILL "$rec_pid"
    wait "$rec_pid" 2>/dev/null || true
    # Front to back, the cut file reads up to its last complete chunk.
    s=$(check "$work/cut.mcap" --stream --min-ticks 1000) || fail "stream reader on the cut file: $s"
    echo "cut: $s"
    [[ $(json_field "$s" complete) == false ]] || fail "a killed recording reads as complete"
    "$TROCAR_RECORD" --recover "$work/cut.mcap" "$work/recovered.mcap" || fail "--recover failed"
    r=$(check "$work/recovered.mcap" --config "$SIM_CONFIG") || fail "reader on the recovered file: $r"
    echo "recovered: $r"
    [[ $(json_field "$r" messages) == $(json_field "$s" messages) ]] ||
      fail "recovered $(json_field "$r" messages) messages, the cut file holds $(json_field "$s" messages)"
    [[ $(json_field "$r" telemetry.count) == $(json_field "$s" telemetry.count) ]] ||
      fail "recovered telemetry count differs"
    ;;
  bad_input)
    # An unwritable path: a clear error before anything is subscribed.
    rc=0
    err=$("$TROCAR_RECORD" --domain "$domain" -o /nonexistent-dir/x.mcap 2>&1) || rc=$?
    [[ $rc -eq 2 ]] || fail "unwritable path: exit $rc, want 2"
    grep -q "cannot open /nonexistent-dir/x.mcap for writing: No such file or directory" <<<"$err" ||
      fail "unwritable path: '$err'"
    echo "unwritable: $err"

    # A full disk: the recorder stops writing with a clear error, counts what it could not
    # write, and the file stays readable up to its last complete chunk.
    mkdir "$work/full"
    # 1 MiB: the schemas, channels and the daemon's config before the first chunk take ~230 KB,
    # and the recovered file must still hold at least two chunks (the corrupt case below).
    mount -t tmpfs -o size=1m tmpfs "$work/full" || fail "cannot mount a tmpfs (needs root)"
    mounted="$work/full"
    start_trocard "$ARM_CONFIG" 8
    start_recorder "$work/full/run.mcap" --chunk-period 0.2
    for _ in $(seq 300); do
      grep -q "No space left on device" "$work/record.log" && break
      sleep 0.05
    done
    sleep 0.5
    rc=0
    kill -TERM "$rec_pid" 2>/dev/null || true
    wait "$rec_pid" || rc=$?
    cat "$work/record.log"
    [[ $rc -eq 1 ]] || fail "full disk: trocar-record exited $rc, want 1"
    grep -q "No space left on device" "$work/record.log" || fail "full disk: no clear error"
    grep -Eq "lost [1-9][0-9]* \(queue 0, write [1-9]" "$work/record.log" ||
      fail "full disk: the samples not written are not counted"
    "$TROCAR_RECORD" --recover "$work/full/run.mcap" "$work/full-recovered.mcap" ||
      fail "--recover of the full-disk file failed"
    r=$(check "$work/full-recovered.mcap" --config "$ARM_CONFIG" --min-ticks 100) ||
      fail "reader on the recovered full-disk file: $r"
    echo "full disk, recovered: $r"
    full_r=$r
    umount "$work/full" && mounted=""
    wait "$trocard_pid" || fail "trocard failed"

    # A slow disk (every write batch delayed): the queue overflows, and the loss is counted,
    # logged and in the file's closing metadata.
    start_trocard "$SIM_CONFIG" 4
    start_recorder "$work/slow.mcap" --queue 256 --test-write-delay-ms 1500
    sleep 3
    kill -TERM "$rec_pid"
    rc=0
    wait "$rec_pid" || rc=$?
    cat "$work/record.log"
    [[ $rc -eq 1 ]] || fail "slow disk: trocar-record exited $rc, want 1 (samples lost)"
    grep -q "queue full" "$work/record.log" || fail "slow disk: the loss is not logged"
    r=$(check "$work/slow.mcap") && fail "the reader calls a lossy file lossless... (it should see gaps): $r"
    grep -q '"gaps":[1-9]' <<<"$r" || fail "slow disk: reader: $r"
    lost=$(check "$work/slow.mcap" --print-metadata trocar.recorder.end lost_total)
    [[ $lost -gt 0 ]] || fail "slow disk: lost_total in the metadata is '$lost'"
    echo "slow disk: lost_total $lost"

    # Bad files to --recover: not MCAP, cut before its header, corrupt inside a chunk.
    echo "tick,position" >"$work/not.mcap"
    rc=0
    err=$("$TROCAR_RECORD" --recover "$work/not.mcap" "$work/o1.mcap" 2>&1) || rc=$?
    [[ $rc -eq 2 ]] && grep -q "not an MCAP file" <<<"$err" || fail "not MCAP: exit $rc '$err'"
    [[ ! -e $work/o1.mcap ]] || fail "not MCAP: an output was created"
    echo "not mcap: $err"
    head -c 20 "$work/full-recovered.mcap" >"$work/short.mcap"
    rc=0
    err=$("$TROCAR_RECORD" --recover "$work/short.mcap" "$work/o2.mcap" 2>&1) || rc=$?
    [[ $rc -eq 2 ]] && grep -q "nothing to recover" <<<"$err" || fail "cut header: exit $rc '$err'"
    echo "cut header: $err"
    # Damage inside the second chunk's compressed records (past its fixed fields and "zstd").
    cp "$work/full-recovered.mcap" "$work/corrupt.mcap"
    second=$(json_field "$full_r" 'chunk_offsets[1]')
    [[ -n $second && $second != undefined ]] || fail "the recovered full-disk file has one chunk: $full_r"
    printf '\xde\xad\xbe\xef\xde\xad\xbe\xef' |
      dd of="$work/corrupt.mcap" bs=1 seek=$((second + 9 + 36 + 4 + 8 + 200)) conv=notrunc status=none
    rc=0
    err=$("$TROCAR_RECORD" --recover "$work/corrupt.mcap" "$work/o3.mcap" 2>&1) || rc=$?
    [[ $rc -eq 1 ]] && grep -q "corrupt record, recovered everything before it" <<<"$err" ||
      fail "corrupt: exit $rc '$err'"
    echo "corrupt: $err"
    r=$(check "$work/o3.mcap" --config "$ARM_CONFIG" --min-ticks 100) ||
      fail "reader on the corrupt file's recovery: $r"
    echo "corrupt, recovered: $r"
    ;;
  trocarctl_mcap)
    # The ad-hoc form: trocarctl record --mcap, same recorder, same checks.
    start_trocard "$SIM_CONFIG" 5
    "$TROCARCTL" --domain "$domain" --arm "$arm" record --duration 2.5 --mcap "$work/ctl.mcap" \
      >"$work/record.log" 2>&1 || fail "trocarctl record --mcap failed"
    cat "$work/record.log"
    # Started after trocard: DaemonInfo (transient-local) still comes. Without --ros2-telemetry
    # the ROS topics are recorded but not their per-tick mirrors of the telemetry.
    r=$(check "$work/ctl.mcap" --config "$SIM_CONFIG" --expect-lossless --min-ticks 2000 \
      --ros-ns "/$arm" --expect-no-ros-telemetry) ||
      fail "reader: $r"
    echo "$r"
    ;;
  stalled_recorder)
    # A recorder stopped (SIGSTOP) longer than the daemon's writer history (2000 samples): DDS
    # drops ticks before the recorder can take them. That loss is not the recorder's queue's,
    # but it is counted (tick gaps), logged, in the metadata and in the exit status.
    start_recorder "$work/stall.mcap"
    start_trocard "$SIM_CONFIG" 8
    sleep 1.5
    kill -STOP "$rec_pid"
    sleep 4
    kill -CONT "$rec_pid"
    stop_recorder_after_trocard
    [[ $rc -eq 1 ]] || fail "stalled recorder: exit $rc, want 1 (ticks missing)"
    grep -q "never arrived" "$work/record.log" || fail "stalled recorder: the gap is not logged"
    r=$(check "$work/stall.mcap") && fail "the reader finds no gap in a stalled recording: $r"
    missing=$(check "$work/stall.mcap" --print-metadata trocar.recorder.end telemetry_ticks_missing)
    want=$(($(json_field "$r" telemetry.last) - $(json_field "$r" telemetry.first) + 1 - $(json_field "$r" telemetry.count)))
    [[ $want -gt 0 && $missing -eq $want ]] ||
      fail "stalled recorder: metadata says $missing ticks missing, the file misses $want"
    echo "stalled recorder: $missing ticks missing, counted and in the metadata"
    ;;
  ros2_channels)
    # The ROS 2 / CRTK profile's topics, out and in: one message per tick on each per-tick topic,
    # the latched state, and the state commands a ROS client sent, each decoded from its ros2msg
    # schema by Foxglove's ROS 2 packages.
    start_recorder "$work/ros.mcap" --ros2-telemetry
    start_trocard "$SIM_CONFIG" 4
    cmds="unhome,frobnicate,resume"
    node -e '
      const { parse } = require(process.argv[1] + "/node_modules/@foxglove/rosmsg");
      const { MessageWriter } = require(process.argv[1] + "/node_modules/@foxglove/rosmsg2-serialization");
      const sep = "=".repeat(80);
      const w = new MessageWriter(parse(`std_msgs/Header header\nstring string\n${sep}\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n${sep}\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n`, { ros2: true }));
      process.argv[2].split(",").forEach((s, i) => {
        const b = w.writeMessage({ header: { stamp: { sec: 0, nanosec: 0 }, frame_id: "" }, string: s });
        console.log(`${1000000000 + i * 20000000} ${Buffer.from(b).toString("hex")}`);
      });' "$JS_DIR" "$cmds" >"$work/commands.txt" || fail "encoding the state commands"
    sleep 1.5
    # Two readers: the daemon's and the recorder's.
    "$TROCAR_ROS_TAP" write --domain "$domain" --topic "rt/$arm/state_command" \
      --type crtk_msgs/msg/StringStamped --in "$work/commands.txt" --readers 2 \
      >"$work/tap.log" 2>&1 || fail "trocar-ros-tap write: $(cat "$work/tap.log")"
    stop_recorder_after_trocard
    [[ $rc -eq 0 ]] || fail "trocar-record exited $rc (0: nothing lost)"
    r=$(check "$work/ros.mcap" --expect-lossless --ros-ns "/$arm" --expect-ros \
      --expect-state-commands "$cmds") || fail "reader: $r"
    echo "$r"
    expect_every_tick "$r"
    ;;
  no_daemon_info)
    # No daemon at all: the recording is still complete and lossless, without trocar.daemon; a
    # warning and the stop summary say so; exit 0.
    start_recorder "$work/empty.mcap"
    sleep 1
    kill -TERM "$rec_pid"
    rc=0
    wait "$rec_pid" || rc=$?
    cat "$work/record.log"
    [[ $rc -eq 0 ]] || fail "no daemon: trocar-record exited $rc, want 0"
    grep -q "no DaemonInfo from arm '$arm' came before the stop" "$work/record.log" ||
      fail "no daemon: no warning"
    grep -q "^no DaemonInfo came from the daemon: the file has no trocar.daemon metadata" \
      "$work/record.log" || fail "no daemon: the summary does not say so"
    r=$(check "$work/empty.mcap" --expect-lossless --expect-no-daemon-info) || fail "reader: $r"
    echo "$r"
    ;;
  late_recorder)
    # A recorder that joins half a second after trocard (its reader matched after ~500 ticks were
    # written; under load, discovery alone can take tens of ticks) still gets every tick from
    # 1: the reliable writers are transient-local and keep the last 2000 (the 1500 left are the
    # recorder's margin to start and match on a loaded machine).
    start_trocard "$SIM_CONFIG" 4
    sleep 0.5
    start_recorder "$work/late.mcap"
    stop_recorder_after_trocard
    [[ $rc -eq 0 ]] || fail "trocar-record exited $rc (0: nothing lost)"
    r=$(check "$work/late.mcap" --config "$SIM_CONFIG" --expect-lossless --min-ticks 3000) ||
      fail "reader: $r"
    echo "$r"
    expect_every_tick "$r"
    ;;
  *)
    fail "unknown case $case_name"
    ;;
esac
echo "PASS: $case_name"
