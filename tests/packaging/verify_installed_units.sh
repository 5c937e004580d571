#!/usr/bin/env bash
# Installs the `daemon` component of a built tree into a scratch root with the package's layout
# (DESTDIR, prefix /usr; nothing touches the host's /etc or /lib/systemd) and runs
# verify_units.sh on it.
#
#   verify_installed_units.sh BINARY_DIR
set -uo pipefail
bin=${1:?usage: verify_installed_units.sh BINARY_DIR}
here=$(cd "$(dirname "$0")" && pwd)
root=$(mktemp -d /tmp/trocar-units-test.XXXXXX)
trap 'rm -rf "$root"' EXIT
if ! DESTDIR="$root" cmake --install "$bin" --prefix /usr --component daemon >"$root.log" 2>&1; then
  cat "$root.log"; rm -f "$root.log"
  echo "FAIL: cmake --install of the daemon component failed"; exit 1
fi
rm -f "$root.log"
"$here/verify_units.sh" "$root"
