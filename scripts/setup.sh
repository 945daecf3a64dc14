#!/usr/bin/env bash
# Installs the Debian packages mssplace needs, only those missing. Idempotent
# and quiet when everything is present. Run as root (or with sudo available).
#   scripts/setup.sh          build + test dependencies
#   scripts/setup.sh --dev    also python3-torch/torchvision/sklearn (golden generators, compare_torch.py)
set -euo pipefail
PKGS=(g++ cmake make pkg-config libeigen3-dev nlohmann-json3-dev doctest-dev libbenchmark-dev
      libstb-dev libcli11-dev libnanoflann-dev libhnswlib-dev libopenblas-dev
      libopenblas-openmp-dev libopenmpi-dev openmpi-bin  # MPI: train over ranks (docs/distributed.md)
      clang libfuzzer-14-dev)  # scripts/fuzz.sh (libFuzzer harnesses, docs/reliability.md)
if [[ "${1:-}" == "--dev" ]]; then
  PKGS+=(python3-torch python3-torchvision python3-sklearn python3-numpy)
fi
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  SUDO=""
  if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
