#!/usr/bin/env bash
# `systemd-analyze verify` and `systemd-analyze security --offline` on the trocard units as
# installed in a scratch root (a `cmake --install` DESTDIR tree or an extracted .deb).
#
#   verify_units.sh ROOT [MAX_EXPOSURE]
#
# Works without a running systemd (containers, CI) and as root: everything is read under --root,
# so ExecStart=/usr/bin/trocard is checked against ROOT/usr/bin/trocard, not the host. The units
# trocard's depend on (sysinit.target, network-online.target, multi-user.target, ...) are copied
# into ROOT from the host's systemd package. Fails on any diagnostic about a trocard unit (verify
# exits 0 on warnings such as an unknown key or an unparsable value, so its output is checked
# too), and first proves on a deliberately broken unit that verify really reports in this
# environment: a verify that cannot run fails this test, it never passes silently.
set -uo pipefail
root=${1:?usage: verify_units.sh ROOT [MAX_EXPOSURE]}
max_exposure=${2:-4.5}
units=(trocard.service trocard@arm0.service trocar-record@arm0.service)
unitdir="$root/usr/lib/systemd/system"

die() { echo "FAIL: $*"; exit 1; }
command -v systemd-analyze >/dev/null ||
  die "systemd-analyze not found: install Debian's 'systemd' package (tools/bootstrap.sh does)"
echo "using $(systemd-analyze --version | head -1)"
[ -f "$unitdir/trocard.service" ] && [ -f "$unitdir/trocard@.service" ] ||
  die "the units are not installed in $unitdir"
[ -x "$root/usr/bin/trocard" ] || die "$root/usr/bin/trocard is not installed"
[ -f "$unitdir/trocar-record@.service" ] || die "trocar-record@.service is not installed in $unitdir"
[ -x "$root/usr/bin/trocar-record" ] || die "$root/usr/bin/trocar-record is not installed"
grep -q '^ExecStart=/usr/bin/trocar-record --arm %i ' "$unitdir/trocar-record@.service" ||
  die "installed trocar-record@.service: ExecStart= is not the installed /usr/bin/trocar-record"

host_unitdir=""
for d in /usr/lib/systemd/system /lib/systemd/system; do
  [ -f "$d/sysinit.target" ] && { host_unitdir=$d; break; }
done
[ -n "$host_unitdir" ] ||
  die "no sysinit.target on this host: verify needs the base units of Debian's 'systemd' package"
for f in "$host_unitdir"/*; do
  b=$(basename "$f")
  case "$b" in trocard* | trocar-record*) continue ;; esac
  [ -e "$unitdir/$b" ] || cp -a "$f" "$unitdir/"
done

# verify UNIT...: prints the diagnostics that concern trocard units, returns 1 if any (or rc≠0).
run_verify() {
  local out rc
  out=$(SYSTEMD_LOG_COLOR=0 systemd-analyze verify --man=no --recursive-errors=no \
          --root="$root" "$@" 2>&1)
  rc=$?
  # Diagnostics name the unit or its file; other units' chatter is shown but not judged.
  local ours
  ours=$(printf '%s\n' "$out" | grep -E 'trocard|trocar-record' || true)
  [ -n "$out" ] && printf '%s\n' "$out" | sed 's/^/  | /'
  [ $rc -eq 0 ] && [ -z "$ours" ]
}

# 1. Control: a broken copy must be reported, else verify is not checking anything here.
broken="$unitdir/trocard-broken@.service"
sed -e 's/^Type=notify/Type=notfy/' -e 's|^ExecStart=/usr/bin/trocard|ExecStart=/usr/bin/trocard-missing|' \
    "$unitdir/trocard@.service" > "$broken"
echo "control: verify on a broken unit (must report):"
if run_verify trocard-broken@arm0.service; then
  rm -f "$broken"
  die "systemd-analyze verify reported nothing on a broken unit: it cannot verify here"
fi
rm -f "$broken"

# 2. The real units.
echo "verify ${units[*]}:"
run_verify "${units[@]}" || die "systemd-analyze verify found problems in the trocard units"
echo "ok   systemd-analyze verify: no diagnostics"

# 3. Exposure score (lower is safer; 10 is an unconfined root service).
for u in "${units[@]}"; do
  out=$(SYSTEMD_LOG_COLOR=0 systemd-analyze security --offline=yes --root="$root" --no-pager "$u" 2>&1)
  rc=$?
  level=$(printf '%s\n' "$out" | sed -n 's/.*Overall exposure level for [^:]*: \([0-9.]*\).*/\1/p')
  [ $rc -eq 0 ] && [ -n "$level" ] || { printf '%s\n' "$out"; die "systemd-analyze security failed on $u"; }
  awk -v l="$level" -v m="$max_exposure" 'BEGIN { exit !(l <= m) }' ||
    { printf '%s\n' "$out" | grep '✗'; die "$u: exposure $level > $max_exposure"; }
  echo "ok   systemd-analyze security $u: exposure $level (limit $max_exposure)"
done
