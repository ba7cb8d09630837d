#!/usr/bin/env bash
# Installs exactly the Debian 12 packages RVE-Repair needs that are missing.
# Does nothing (in well under a second) when all are present; downloads
# nothing but Debian packages. Runs apt-get as root, or through sudo.
set -euo pipefail

packages=(
  build-essential cmake ccache git
  libeigen3-dev libcgal-dev libgmp-dev libmpfr-dev libboost-dev
  libtbb-dev libembree-dev
  libhdf5-dev hdf5-tools libssl-dev libexpat1-dev zlib1g-dev liblz4-dev liblzma-dev pkg-config
  libopenmpi-dev openmpi-bin
  libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev nlohmann-json3-dev libspdlog-dev libfmt-dev
  python3 python3-matplotlib python3-h5py
  gmsh calculix-ccx
)

# One dpkg-query call for all packages: fast when nothing is missing.
missing=()
while read -r name status; do
  [[ "$status" == "installed" ]] || missing+=("$name")
done < <(dpkg-query -W -f='${Package} ${db:Status-Status}\n' "${packages[@]}" 2>/dev/null || true)
# Packages dpkg has never heard of are absent from the output above.
for p in "${packages[@]}"; do
  dpkg-query -W -f='${db:Status-Status}' "$p" 2>/dev/null | grep -qx installed || {
    [[ " ${missing[*]-} " == *" $p "* ]] || missing+=("$p")
  }
done

if [[ ${#missing[@]} -eq 0 ]]; then
  exit 0
fi

echo "setup: installing ${missing[*]}" >&2
sudo=()
if [[ $(id -u) -ne 0 ]]; then
  command -v sudo >/dev/null || { echo "setup: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  sudo=(sudo)
fi
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update -qq
"${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
