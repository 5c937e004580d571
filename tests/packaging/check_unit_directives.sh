#!/usr/bin/env bash
# Asserts the hardening and service-management directives of the trocard units
# (what `systemd-analyze security` scores, stated as exact expectations) and that the forbidden
# ones are absent.
#
#   check_unit_directives.sh UNIT_FILE...          exit 0 iff every unit passes
#   check_unit_directives.sh --self-test UNIT_FILE mutates copies of the unit: every violation
#                                                  must be caught, a comment-only change must not
#
# Values are read with systemd's rules: comments and blank lines ignored, `\` continues a line,
# for list settings (capabilities, address families) assignments accumulate and an empty one
# resets, for every other setting the last assignment wins.
set -uo pipefail

# key → required value ("*" = any non-empty value, checked further below).
REQUIRED_SERVICE=(
  "Type=notify"
  "NotifyAccess=main"
  "WatchdogSec=*"
  "Restart=on-failure"
  "User=*"
  "StateDirectory=*"
  "LimitRTPRIO=*"
  "LimitMEMLOCK=infinity"
  "NoNewPrivileges=yes"
  "ProtectSystem=strict"
  "ProtectHome=yes"
  "PrivateTmp=yes"
  "ProtectKernelTunables=yes"
  "ProtectKernelModules=yes"
  "ProtectControlGroups=yes"
  "LockPersonality=yes"
  "MemoryDenyWriteExecute=yes"
  "SystemCallArchitectures=native"
)
# Exact sets (order free).
CAPABILITIES="CAP_IPC_LOCK CAP_SYS_NICE"
ADDRESS_FAMILIES="AF_CAN AF_INET AF_INET6 AF_NETLINK AF_UNIX"
# Forbidden anywhere in the unit, with the reason printed on failure.
FORBIDDEN=(
  "CPUSchedulingPolicy|process-wide SCHED_FIFO leaks into the DDS threads; the daemon sets FIFO on its RT thread only"
  "CPUSchedulingPriority|goes with CPUSchedulingPolicy= (process-wide RT priority)"
  "RestrictRealtime|forbids the SCHED_FIFO the control thread needs"
  "DynamicUser|the learned weights need a stable owner (static user from sysusers.d)"
  "PrivateNetwork|the daemon needs the host's CAN and DDS interfaces"
)

# Prints "Section<TAB>Key<TAB>Value" for every assignment of a unit file.
assignments() {
  awk '
    { sub(/\r$/, "") }
    cont != "" { $0 = cont $0; cont = "" }
    /\\$/ { cont = substr($0, 1, length($0) - 1) " "; next }
    /^[ \t]*([#;].*)?$/ { next }
    /^[ \t]*\[.*\][ \t]*$/ { s = $0; gsub(/^[ \t]*\[|\][ \t]*$/, "", s); section = s; next }
    {
      i = index($0, "="); if (i == 0) { print section "\t" $0 "\t<no =>"; next }
      k = substr($0, 1, i - 1); v = substr($0, i + 1)
      gsub(/^[ \t]+|[ \t]+$/, "", k); gsub(/^[ \t]+|[ \t]+$/, "", v)
      print section "\t" k "\t" v
    }' "$1"
}

# Reads a unit into LAST[Section.Key] (last assignment wins), LIST[Section.Key] (assignments
# accumulated, an empty one resets) and SEEN[Key]; sets MALFORMED if a line is not Key=Value.
load_unit() {  # file
  LAST=(); LIST=(); SEEN=(); MALFORMED=0
  local sec key val
  while IFS=$'\t' read -r sec key val; do
    if [ "$val" = "<no =>" ]; then MALFORMED=1; continue; fi
    LAST["$sec.$key"]=$val
    if [ -z "$val" ]; then LIST["$sec.$key"]=""; else LIST["$sec.$key"]+=" $val"; fi
    SEEN["$key"]=1
  done < <(assignments "$1")
}
declare -A LAST LIST SEEN

value_of() {  # section key → effective value, or <unset>
  if [ -n "${LAST[$1.$2]+x}" ]; then printf '%s' "${LAST[$1.$2]}"; else printf '<unset>'; fi
}

set_of() {  # section key → effective set, sorted, space separated
  # shellcheck disable=SC2086
  printf '%s\n' ${LIST[$1.$2]:-} | sed '/^$/d' | sort -u | tr '\n' ' ' | sed 's/ $//'
}

check_unit() {  # file → prints failures, returns their count
  local f=$1 fails=0 name entry key want got
  name=$(basename "$f")
  fail() { echo "FAIL $name: $*"; fails=$((fails + 1)); }
  [ -r "$f" ] || { echo "FAIL $name: cannot read $f"; return 1; }
  load_unit "$f"
  [ "$MALFORMED" -eq 0 ] || fail "a line is neither a section, a comment nor Key=Value"

  for entry in "${REQUIRED_SERVICE[@]}"; do
    key=${entry%%=*}; want=${entry#*=}
    got=$(value_of Service "$key")
    if [ "$got" = "<unset>" ] || [ -z "$got" ]; then
      fail "[Service] $key= is missing (required: $key=$want)"
    elif [ "$want" != "*" ] && [ "$got" != "$want" ]; then
      fail "[Service] $key=$got, required $key=$want"
    fi
  done

  got=$(value_of Service WatchdogSec)
  case "$got" in 0|0s|infinity|off|"<unset>") fail "WatchdogSec=$got does not arm the watchdog" ;; esac
  got=$(value_of Service User)
  case "$got" in root|0) fail "User=$got: the daemon must run as its dedicated system user" ;; esac
  got=$(value_of Service LimitRTPRIO)
  if ! [[ "$got" =~ ^[0-9]+$ ]] || [ "$got" -lt 1 ] || [ "$got" -gt 99 ]; then
    fail "LimitRTPRIO=$got is not an RT priority 1..99"
  fi

  for key in AmbientCapabilities CapabilityBoundingSet; do
    got=$(set_of Service "$key")
    [ "$got" = "$CAPABILITIES" ] || fail "$key= gives {$got}, required exactly {$CAPABILITIES}"
  done
  got=$(set_of Service RestrictAddressFamilies)
  [ "$got" = "$ADDRESS_FAMILIES" ] ||
    fail "RestrictAddressFamilies= allows {$got}, required exactly {$ADDRESS_FAMILIES}"

  for entry in "${FORBIDDEN[@]}"; do
    key=${entry%%|*}
    if [ -n "${SEEN[$key]+x}" ]; then
      fail "$key= must not be set: ${entry#*|}"
    fi
  done

  got=$(value_of Service ExecStart)
  case "$got" in
    *trocard*--config*) ;;
    *) fail "ExecStart=$got does not start trocard with --config" ;;
  esac
  case "$name" in
    *@.service) case "$got" in *"/etc/trocar/%i.yaml"*) ;;
                  *) fail "template ExecStart= must read /etc/trocar/%i.yaml, got: $got" ;; esac ;;
  esac
  [ "$(value_of Install WantedBy)" = "multi-user.target" ] ||
    fail "[Install] WantedBy=multi-user.target is missing"

  [ "$fails" -eq 0 ] && echo "ok   $name: every required directive present, none forbidden"
  return "$fails"
}

self_test() {  # file
  local unit=$1 rc=0 i desc expr out
  tmp=$(mktemp -d /tmp/trocar-unit-selftest.XXXXXX)  # global: the EXIT trap needs it
  trap 'rm -rf "$tmp"' EXIT
  # description | sed program; each mutation must make check_unit fail.
  local mutations=(
    "Type= removed|/^Type=/d"
    "Type=simple|s/^Type=.*/Type=simple/"
    "NotifyAccess=all|s/^NotifyAccess=.*/NotifyAccess=all/"
    "WatchdogSec=0|s/^WatchdogSec=.*/WatchdogSec=0/"
    "ProtectSystem=full|s/^ProtectSystem=.*/ProtectSystem=full/"
    "ProtectHome= removed|/^ProtectHome=/d"
    "MemoryDenyWriteExecute=no later|/^\\[Install\\]/i MemoryDenyWriteExecute=no"
    "CPUSchedulingPolicy=fifo added|/^\\[Service\\]/a CPUSchedulingPolicy=fifo"
    "RestrictRealtime=yes added|/^\\[Service\\]/a RestrictRealtime=yes"
    "CAP_NET_ADMIN added|s/^AmbientCapabilities=.*/& CAP_NET_ADMIN/"
    "bounding set reset later|/^\\[Install\\]/i CapabilityBoundingSet="
    "bounding set inverted|s/^CapabilityBoundingSet=/CapabilityBoundingSet=~/"
    "AF_CAN dropped|s/^RestrictAddressFamilies=.*/RestrictAddressFamilies=AF_INET AF_INET6 AF_NETLINK AF_UNIX/"
    "AF_PACKET added|s/^RestrictAddressFamilies=.*/& AF_PACKET/"
    "User=root|s/^User=.*/User=root/"
    "LimitMEMLOCK=64K|s/^LimitMEMLOCK=.*/LimitMEMLOCK=64K/"
    "Restart=always|s/^Restart=.*/Restart=always/"
  )
  for i in "${!mutations[@]}"; do
    desc=${mutations[$i]%%|*}; expr=${mutations[$i]#*|}
    sed -e "$expr" "$unit" > "$tmp/$(basename "$unit")"
    if cmp -s "$unit" "$tmp/$(basename "$unit")"; then
      echo "FAIL self-test: mutation '$desc' did not change the unit (the test is stale)"; rc=1
    elif out=$(check_unit "$tmp/$(basename "$unit")"); then
      echo "FAIL self-test: mutation '$desc' was not caught"; rc=1
    else
      echo "ok   caught: $desc → $(echo "$out" | head -1 | cut -c1-110)"
    fi
  done
  # Comments and the same directives spelt in a comment must not change the verdict.
  sed -e '/^\[Service\]/a # CPUSchedulingPolicy=fifo  (a comment is not a directive)' \
      -e '/^\[Service\]/a ; RestrictRealtime=yes' "$unit" > "$tmp/$(basename "$unit")"
  if ! out=$(check_unit "$tmp/$(basename "$unit")"); then
    echo "FAIL self-test: a comment was read as a directive:"; echo "$out"; rc=1
  else
    echo "ok   comments are not directives"
  fi
  return "$rc"
}

if [ "${1:-}" = "--self-test" ]; then
  shift
  [ $# -eq 1 ] || { echo "usage: $0 --self-test UNIT_FILE" >&2; exit 2; }
  self_test "$1"; exit $?
fi
[ $# -ge 1 ] || { echo "usage: $0 UNIT_FILE..." >&2; exit 2; }
total=0
for unit in "$@"; do
  check_unit "$unit"; total=$((total + $?))
done
[ "$total" -eq 0 ] || { echo "$total violation(s)"; exit 1; }
