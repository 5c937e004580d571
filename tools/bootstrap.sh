#!/usr/bin/env bash
# Installs every Debian package trocar needs to build, test and run (idempotent).
# Only Debian's archive is used; nothing else is downloaded.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libspdlog-dev libfmt-dev libyaml-cpp-dev libcli11-dev libsystemd-dev libzstd-dev zlib1g-dev
  cyclonedds-dev cyclonedds-tools
  libgtest-dev libgmock-dev libbenchmark-dev
  liborocos-kdl-dev
  can-utils rt-tests gnuplot-nox
  qemu-system-x86 linux-image-amd64 busybox-static
  systemd dpkg-dev binutils openssl shellcheck
  clang libclang-rt-14-dev clang-format
  libwebsocketpp-dev libasio-dev nlohmann-json3-dev nodejs chromium
)
# npm (trocar-view's page and tests vendor uPlot and the Foxglove client with `npm ci`): Debian's
# package, unless a nodejs that ships its own npm is installed already.
command -v npm >/dev/null 2>&1 || PACKAGES+=(npm)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# node and npm for tests/ros2_foxglove (it installs tools/ros2/node's npm packages from their lock file):
# Debian's, unless a node that brings its own npm (e.g. NodeSource's) is there already.
command -v node >/dev/null 2>&1 || missing+=(nodejs)
command -v npm >/dev/null 2>&1 || missing+=(npm)
if [ ${#missing[@]} -eq 0 ]; then
  echo "bootstrap: all ${#PACKAGES[@]} packages present"
  exit 0
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "bootstrap: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "bootstrap: done"
