#!/usr/bin/env bash
# Installs every Debian 12 package kappa needs to build, test and run.
# Idempotent; run as root (or with sudo available) on a fresh Debian 12 machine.
set -euo pipefail
packages=(
  build-essential cmake ninja-build ccache pkg-config
  libeigen3-dev libcgal-dev libsuitesparse-dev libmetis-dev libopenblas-dev
  libtbb-dev libfmt-dev doctest-dev
  libcli11-dev nlohmann-json3-dev libstb-dev zlib1g-dev
  pybind11-dev python3-dev python3-numpy python3-pytest
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages already installed"
  exit 0
fi
sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
echo "setup: installing ${missing[*]}"
"${sudo_cmd[@]}" apt-get update -q
DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
