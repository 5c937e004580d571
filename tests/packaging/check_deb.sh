#!/usr/bin/env bash
# Builds the Debian packages from an already-built tree (cpack), extracts `trocar` into a scratch
# root (dpkg -x, nothing is installed on the host), and checks it: control fields and runtime
# dependencies, conffiles and maintainer scripts, the installed files, the installed units
# (directives and systemd-analyze verify), and the installed trocard --check-config on the
# installed example config (exit 0) and on broken copies of it (exit 2).
#
#   check_deb.sh BINARY_DIR SOURCE_DIR
set -uo pipefail
bin=${1:?usage: check_deb.sh BINARY_DIR SOURCE_DIR}
src=${2:?usage: check_deb.sh BINARY_DIR SOURCE_DIR}
here=$(cd "$(dirname "$0")" && pwd)
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
die() { echo "FAIL: $*"; exit 1; }
ok() { echo "ok   $*"; }

for tool in cpack dpkg-deb dpkg-shlibdeps dpkg readelf systemd-sysusers systemd-tmpfiles; do
  command -v "$tool" >/dev/null || die "$tool not found (Debian packages cmake, dpkg-dev, binutils, systemd)"
done
scratch=$(mktemp -d /tmp/trocar-deb-test.XXXXXX)
trap 'rm -rf "$scratch"' EXIT

# 1. Build the packages (reuses the built tree: cpack's preinstall step only checks it).
echo "cpack (log: $scratch/cpack.log)"
if ! cpack --config "$bin/CPackConfig.cmake" -G DEB -B "$scratch/pkg" >"$scratch/cpack.log" 2>&1; then
  cat "$scratch/cpack.log"
  find "$scratch/pkg" -name '*Output.log' -exec sh -c 'echo "--- $1"; tail -40 "$1"' _ {} \;
  die "cpack failed"
fi
debs=("$scratch"/pkg/trocar_*.deb)
[ ${#debs[@]} -eq 1 ] && [ -f "${debs[0]}" ] || { cat "$scratch/cpack.log"; die "no trocar_*.deb built"; }
deb=${debs[0]}
ok "built $(basename "$deb") ($(stat -c %s "$deb") bytes)"

# 2. Control fields.
field() { dpkg-deb -f "$deb" "$1"; }
[ "$(field Package)" = trocar ] || fail "Package: $(field Package), expected trocar"
arch=$(dpkg --print-architecture)
[ "$(field Architecture)" = "$arch" ] || fail "Architecture: $(field Architecture), expected $arch"
depends=$(field Depends)
echo "Depends: $depends"
has_dep() { printf '%s\n' "$depends" | tr ',' '\n' | sed 's/^ *//; s/ .*//' | grep -qx "$1"; }
has_dep systemd || fail "Depends lacks systemd (postinst runs systemd-sysusers/systemd-tmpfiles)"
# Every shared library trocard links must come from a package it depends on: the owners are
# looked up with dpkg -S on the libraries the built trocard resolves.
[ -x "$bin/bin/trocard" ] || die "$bin/bin/trocard is not built"
while read -r lib; do
  path=$(ldconfig -p | awk -v l="$lib" '$1 == l { print $NF; exit }')
  [ -n "$path" ] || { fail "cannot resolve $lib"; continue; }
  owner=$(dpkg -S "$(readlink -f "$path")" 2>/dev/null | head -1 | cut -d: -f1)
  [ -n "$owner" ] || owner=$(dpkg -S "$path" 2>/dev/null | head -1 | cut -d: -f1)
  if [ -z "$owner" ]; then
    fail "$lib ($path) belongs to no Debian package: the .deb would not run on a cart"
  else
    # The dependency may name the package or a virtual package it provides (Debian's shlibs
    # for spdlog name libspdlog1.10-fmt9, provided by libspdlog1.10, to track fmt's ABI).
    found=""
    for name in "$owner" $(dpkg-query -W -f='${Provides}' "$owner" 2>/dev/null |
                           tr ',' '\n' | sed 's/^ *//; s/ .*//'); do
      has_dep "$name" && { found=$name; break; }
    done
    if [ -n "$found" ]; then
      ok "$lib → $owner (Depends: $found)"
    else
      fail "$lib comes from $owner, which is not in Depends"
    fi
  fi
done < <(readelf -d "$bin/bin/trocard" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p')

# 3. Conffiles and maintainer scripts.
mkdir -p "$scratch/control"
dpkg-deb -e "$deb" "$scratch/control"
grep -qx /etc/trocar/arm0.yaml "$scratch/control/conffiles" 2>/dev/null ||
  fail "conffiles does not list /etc/trocar/arm0.yaml"
for s in postinst prerm postrm; do
  f="$scratch/control/$s"
  [ -x "$f" ] || { fail "maintainer script $s missing or not executable"; continue; }
  sh -n "$f" || fail "$s: shell syntax error"
done
grep -q 'systemd-sysusers' "$scratch/control/postinst" || fail "postinst does not run systemd-sysusers"
grep -q 'systemd-tmpfiles' "$scratch/control/postinst" || fail "postinst does not run systemd-tmpfiles"
grep -q 'daemon-reload' "$scratch/control/postinst" || fail "postinst does not reload systemd"
grep -q 'systemctl stop' "$scratch/control/prerm" || fail "prerm does not stop the units"
# (commands only: at a line start or after ; && || then do, not inside an echoed message)
if grep -v '^[[:space:]]*#' "$scratch/control/postinst" |
   grep -Eq '(^|[;&|]|then|do)[[:space:]]*(systemctl|deb-systemd-invoke|invoke-rc.d)[[:space:]]+(-[^ ]+[[:space:]]+)*(enable|start|restart|try-restart|reload-or-restart)'; then
  fail "postinst enables/starts/restarts trocard: an arm is started by the operator only"
fi
[ $fails -eq 0 ] && ok "conffiles, postinst, prerm, postrm"

# 4. Extract into a scratch root and check the files.
root="$scratch/root"
dpkg -x "$deb" "$root" || die "dpkg -x failed"
expected=(
  usr/bin/trocard
  usr/lib/systemd/system/trocard.service
  usr/lib/systemd/system/trocard@.service
  usr/lib/systemd/system/trocar-record@.service
  usr/lib/sysusers.d/trocar.conf
  usr/lib/tmpfiles.d/trocar.conf
  etc/trocar/arm0.yaml
  usr/share/doc/trocar/README.md
  usr/share/doc/trocar/INSTALL.md
  usr/share/doc/trocar/examples/arm0.yaml
  usr/share/doc/trocar/examples/80-can0.network
)
[ -x "$bin/bin/trocarctl" ] && expected+=(usr/bin/trocarctl)
[ -x "$bin/bin/trocar-record" ] && expected+=(usr/bin/trocar-record)
for idl in "$src"/idl/*.idl; do
  [ -f "$idl" ] && expected+=("usr/share/trocar/idl/$(basename "$idl")")
done
for f in "${expected[@]}"; do
  [ -e "$root/$f" ] || fail "$f is not in the package"
done
[ -x "$root/usr/bin/trocard" ] || fail "usr/bin/trocard is not executable"
for f in trocar-bench trocar-demo trocar-sim-drive; do
  [ -e "$root/usr/bin/$f" ] && fail "$f belongs in trocar-tools, not in the cart's package"
done
grep -q '^u *trocar ' "$root/usr/lib/sysusers.d/trocar.conf" || fail "sysusers.d does not create user trocar"
grep -qx 'ExecStart=/usr/bin/trocard --config /etc/trocar/%i.yaml' \
  "$root/usr/lib/systemd/system/trocard@.service" || fail "installed template has the wrong ExecStart="
cmp -s "$root/etc/trocar/arm0.yaml" "$src/systemd/examples/arm0.yaml" ||
  fail "/etc/trocar/arm0.yaml differs from systemd/examples/arm0.yaml"
[ $fails -eq 0 ] && ok "${#expected[@]} expected files in the package"

# 4b. What postinst does, inside the scratch root (--root: the host's users are not touched):
# the sysusers.d file creates user trocar, the tmpfiles.d file its state directory.
if systemd-sysusers --root="$root" >"$scratch/sysusers.log" 2>&1; then
  uid=$(awk -F: '$1 == "trocar" { print $3 }' "$root/etc/passwd" 2>/dev/null)
  shell=$(awk -F: '$1 == "trocar" { print $7 }' "$root/etc/passwd" 2>/dev/null)
  if [ -z "$uid" ]; then
    fail "systemd-sysusers did not create user trocar"
  elif [ "$uid" -ge 1000 ] || [ "$uid" -eq 0 ]; then
    fail "user trocar got uid $uid, not a system uid"
  elif [ "$shell" != /usr/sbin/nologin ]; then
    fail "user trocar has shell $shell, expected /usr/sbin/nologin"
  else
    ok "systemd-sysusers: system user trocar (uid $uid, no login)"
    if systemd-tmpfiles --root="$root" --create >"$scratch/tmpfiles.log" 2>&1; then
      st=$(stat -c '%a %u' "$root/var/lib/trocar" 2>/dev/null)
      [ "$st" = "750 $uid" ] && ok "systemd-tmpfiles: /var/lib/trocar 0750 trocar" ||
        fail "/var/lib/trocar is '$st', expected '750 $uid'"
    else
      cat "$scratch/tmpfiles.log"; fail "systemd-tmpfiles --create failed"
    fi
  fi
else
  cat "$scratch/sysusers.log"; fail "systemd-sysusers failed on the package's sysusers.d file"
fi

# 5. The installed trocard on the installed config.
trocard="$root/usr/bin/trocard"
out=$("$trocard" --check-config "$root/etc/trocar/arm0.yaml" 2>&1); rc=$?
echo "  | $out"
[ $rc -eq 0 ] && ok "installed trocard --check-config /etc/trocar/arm0.yaml: exit 0" ||
  fail "installed trocard --check-config on the installed example config: exit $rc, expected 0"
grep -q '^state_directory: /var/lib/trocar$' "$root/etc/trocar/arm0.yaml" ||
  fail "the cart config's state_directory is not /var/lib/trocar (the units' StateDirectory=)"
grep -q '^arm_id: arm0$' "$root/etc/trocar/arm0.yaml" || fail "arm0.yaml does not say arm_id: arm0"

check_broken() {  # description, sed program, text the message must contain
  sed -e "$2" "$root/etc/trocar/arm0.yaml" > "$scratch/broken.yaml"
  cmp -s "$root/etc/trocar/arm0.yaml" "$scratch/broken.yaml" && { fail "broken copy '$1' is unchanged"; return; }
  out=$("$trocard" --check-config "$scratch/broken.yaml" 2>&1); rc=$?
  echo "  | $out"
  if [ $rc -ne 2 ]; then
    fail "trocard --check-config on a config with $1: exit $rc, expected 2"
  elif ! printf '%s' "$out" | grep -q -- "$3"; then
    fail "the message for $1 does not name '$3'"
  else
    ok "trocard --check-config with $1: exit 2"
  fi
}
check_broken "an unknown key" '$a no_such_key: 1' no_such_key
check_broken "a misspelt period" 's/^period_s:.*/period_s: fast/' period_s

# 6. The installed units: required directives, and systemd-analyze verify under the root.
"$here/check_unit_directives.sh" "$root"/usr/lib/systemd/system/trocard{,@}.service ||
  fail "installed units lack required directives"
"$here/verify_units.sh" "$root" || fail "systemd-analyze on the installed units"

# 7. trocar-tools, if built: tools only.
for tdeb in "$scratch"/pkg/trocar-tools_*.deb; do
  [ -f "$tdeb" ] || continue
  dpkg-deb -c "$tdeb" | grep -q '/usr/bin/trocard$' && fail "trocar-tools contains trocard"
  ok "$(basename "$tdeb"): $(dpkg-deb -c "$tdeb" | grep -c '/usr/bin/.') tool(s)"
done

[ $fails -eq 0 ] || { echo "$fails failure(s)"; exit 1; }
echo "all package checks passed"
