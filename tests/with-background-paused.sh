#!/bin/sh
# Runs a test command with tools/test.sh's background work paused: TROCAR_PAUSE_PGID (the
# sanitizer build phase's process group, SCHED_IDLE) is stopped before the command and continued
# after it. For the tests that keep a 1 kHz loop on the real clock: SCHED_IDLE yields the CPU, but
# the kernel work of that build (writing and linking hundreds of MB of instrumented objects) still
# held a SCHED_FIFO control thread off its core for 102 ms once, and one such stall is a tracking
# error no loop can avoid. Without TROCAR_PAUSE_PGID (a plain ctest) it only runs the command.
# tools/test.sh continues the group after the suites in case this script was killed on a timeout.
set -u
pgid=${TROCAR_PAUSE_PGID:-}  # signalled as "-PGID" (dash's kill reads "--" as a pid)
resume() {
  if [ -n "$pgid" ]; then kill -CONT "-$pgid" 2>/dev/null || true; fi
}
trap 'resume; exit 143' TERM
trap 'resume; exit 130' INT
if [ -n "$pgid" ]; then kill -STOP "-$pgid" 2>/dev/null || true; fi
"$@"
rc=$?
resume
exit "$rc"
