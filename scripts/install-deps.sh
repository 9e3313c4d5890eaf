#!/usr/bin/env bash
# Installs every Debian 12 package shark uses (the whole dependency set of the
# project, so later modules need no new set-up). Idempotent: apt is skipped
# when all packages are already present.
set -euo pipefail

# ocl-icd-opencl-dev: Debian's dnnl-config.cmake (its GPU runtime is OpenCL)
# requires find_package(OpenCL) even for CPU-only use.
# libtcmalloc-minimal4: the shark binary's allocator (CMakeLists.txt); the
# runtime library alone, as libgoogle-perftools-dev would pull libunwind-dev.
PACKAGES=(
  build-essential cmake ninja-build ccache pkg-config clang-format
  libbox2d-dev libeigen3-dev libyaml-cpp-dev
  libpcl-dev libopencv-dev coinor-libipopt-dev libmumps-seq-dev libosmesa6-dev
  libtorch-dev libdnnl-dev ocl-icd-opencl-dev libgeographiclib-dev libnlopt-cxx-dev nlohmann-json3-dev libpng-dev
  libtcmalloc-minimal4
  libgtest-dev libgmock-dev libbenchmark-dev parallel
  python3 python3-matplotlib python3-numpy
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present, skipping apt"
  exit 0
fi

echo "install-deps: installing ${#missing[@]} missing packages: ${missing[*]}"
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install-deps: done"
