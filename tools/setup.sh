#!/usr/bin/env bash
# Installs what spreadsim needs (Debian 12 packages), configures and builds it in ./build.
# Idempotent: packages already present are not reinstalled; the build is incremental.
#   --slurm  also installs Slurm and munge (slurmctld slurmd slurm-client munge) for the `slurm` test tier, which
#            starts its own one-node cluster (tests/slurm/local_slurm.sh; .ci/run uses this). Meant for CI and test
#            machines: on a host with systemd the packages enable their services (they fail without a
#            /etc/slurm/slurm.conf, harmlessly, and the tests do not use them).
set -euo pipefail
cd "$(dirname "$0")/.."
packages=(cmake g++ make pkg-config libtbb-dev libeigen3-dev libhdf5-dev libcli11-dev libgtest-dev
          libtomlplusplus-dev nlohmann-json3-dev
          python3 python3-numpy python3-h5py python3-matplotlib python3-paraview)
for arg in "$@"; do
  case "$arg" in
    --slurm) packages+=(slurmctld slurmd slurm-client munge) ;;
    *) echo "setup: unknown option $arg (known: --slurm)" >&2; exit 2 ;;
  esac
done
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release ${SPREADSIM_CMAKE_ARGS:-} >/dev/null
cmake --build build -j"$(nproc)"
