#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Installs every build and test dependency of calibd from Debian 12 packages.
# Idempotent and quiet: does nothing when all packages are already present.
set -euo pipefail

packages=(
  build-essential cmake pkg-config ninja-build
  libeigen3-dev libceres-dev
  libusb-1.0-0-dev libhidapi-dev libudev-dev
  nlohmann-json3-dev libsqlite3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev libspdlog-dev libfmt-dev libsystemd-dev libyaml-cpp-dev
  python3 help2man ccache chromium
  clang-16 clang-format-16 clang-tidy-16 libclang-rt-16-dev
  systemd udev
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0

if [ "$(id -u)" -ne 0 ]; then
  echo "install-deps: missing ${missing[*]}; run as root (or install them with apt-get)" >&2
  exit 1
fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq >/dev/null
apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
