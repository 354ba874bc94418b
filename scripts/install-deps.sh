#!/usr/bin/env bash
# Installs every Debian 12 package occplan needs to build, test and benchmark.
# Idempotent: packages already installed are left alone. Run as root, or it
# prints the sudo line to run instead.
set -euo pipefail

PACKAGES=(
  # toolchain
  build-essential cmake pkg-config git
  # linear algebra, planning, collision, optimisation
  libeigen3-dev
  libompl-dev libboost-serialization-dev libboost-filesystem-dev libboost-system-dev
  libboost-program-options-dev
  libfcl-dev libccd-dev
  coinor-libipopt-dev
  libnlopt-cxx-dev libnlopt-dev
  # neural network (Debian's LibTorch calls the system BLAS: OpenBLAS, not the reference BLAS)
  libtorch-dev libopenblas0-pthread libgloo-dev
  # data formats
  libprotobuf-dev protobuf-compiler
  libyaml-cpp-dev nlohmann-json3-dev libpugixml-dev zlib1g-dev
  # CLI, logs
  libcli11-dev libspdlog-dev libfmt-dev
  # pictures
  libcairo2-dev libgif-dev
  # tests, benchmarks, references
  libgtest-dev libgmock-dev libbenchmark-dev python3-scipy python3-matplotlib
  # fuzzing (libFuzzer with AddressSanitizer and UndefinedBehaviorSanitizer)
  clang libclang-rt-14-dev
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages already installed"
  exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
  echo "install-deps: these packages are missing; run as root:" >&2
  echo "  sudo apt-get update && sudo DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends ${missing[*]}" >&2
  exit 1
fi

echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
apt-get update -q
DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
echo "install-deps: done"
