#!/usr/bin/env bash
# Installs the Debian 12 packages ecml needs, when missing. Works as root, or with sudo.
set -euo pipefail
packages=(
  build-essential cmake pkg-config
  libtorch-dev libopenblas0-pthread libgloo-dev
  libgdal-dev gdal-bin libproj-dev
  libopencv-dev liblzf-dev
  nlohmann-json3-dev libcli11-dev libspdlog-dev libfmt-dev libyaml-cpp-dev libeigen3-dev
  libgtest-dev libgmock-dev googletest libbenchmark-dev
  python3 python3-pandas python3-numpy
  python3-dev pybind11-dev python3-pytest  # the Python module ecml and its tests
  chromium  # the report test renders report.html headless
  clang libclang-rt-14-dev  # libFuzzer and the sanitizers (scripts/fuzz.sh)
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
echo "setup: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "setup: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  SUDO="sudo"
fi
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
