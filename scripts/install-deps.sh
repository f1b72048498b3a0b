#!/usr/bin/env bash
# Installs the Debian 12 packages specden builds against, only those missing.
# Extra package names given as arguments are installed too (CI's sanitizer build).
set -euo pipefail
pkgs=(cmake g++ make libopenimageio-dev openimageio-tools libopencolorio-dev opencolorio-tools
      libopenexr-dev libdnnl-dev doctest-dev nlohmann-json3-dev libopenmpi-dev openmpi-bin python3 python3-dev pybind11-dev python3-numpy python3-pytest python3-openimageio "$@")
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
sudo=""
[ "$(id -u)" -eq 0 ] || sudo=sudo
$sudo apt-get update -q
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q "${missing[@]}"
