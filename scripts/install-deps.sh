#!/usr/bin/env bash
# Installs every build, test and plotting dependency of gradcomp from Debian's
# packages. Idempotent: when everything is present it prints nothing and does
# not touch the package lists.
#
#   scripts/install-deps.sh            build, test and plotting dependencies (with
#                                      pytest and Chromium for the report's browser test)
#   scripts/install-deps.sh --slurm    those, and Slurm with MUNGE (slurm-wlm, munge)
#                                      for the single-node cluster test; the
#                                      packages' own services are not started
set -euo pipefail

with_slurm=0
for arg in "$@"; do
  case "$arg" in
    --slurm) with_slurm=1 ;;
    *) echo "install-deps: unknown option '$arg' (expected --slurm)" >&2; exit 2 ;;
  esac
done

packages=(
  build-essential cmake ninja-build pkg-config git
  clang libclang-rt-dev
  libeigen3-dev
  libceres-dev
  libnlopt-cxx-dev
  coinor-libipopt-dev
  libpagmo-dev
  libgtest-dev libgmock-dev
  libbenchmark-dev
  libcli11-dev
  libtomlplusplus-dev
  nlohmann-json3-dev
  libfmt-dev
  libsqlite3-dev
  libmatio-dev libhdf5-dev zlib1g-dev
  python3 python3-numpy python3-matplotlib
  pybind11-dev python3-pybind11 python3-dev python3-pandas
  python3-pytest chromium fonts-dejavu-core
)
if [ "$with_slurm" -eq 1 ]; then packages+=(slurm-wlm munge); fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

[ ${#missing[@]} -eq 0 ] && exit 0

echo "install-deps: installing ${missing[*]}" >&2
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
# Package scripts must not start system daemons (munged, slurmctld, slurmd) here:
# tests start their own. policy-rc.d answers "not allowed" while we install.
policy=/usr/sbin/policy-rc.d
if [ ! -e "$policy" ]; then
  printf '#!/bin/sh\nexit 101\n' | $SUDO tee "$policy" >/dev/null
  $SUDO chmod 755 "$policy"
  trap '$SUDO rm -f "$policy"' EXIT
fi
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
