#!/usr/bin/env bash
# Installs every Debian package that the build, the tests and the bench need.
# Idempotent: packages already present are skipped by apt-get; `apt-get update` runs once per call.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config
  ocl-icd-opencl-dev opencl-c-headers opencl-clhpp-headers pocl-opencl-icd clinfo
  libclfft-dev libvkfft-dev
  libboost-dev libboost-test-dev
  libopenexr-dev
  libfftw3-dev
  libpng-dev
  libjpeg-dev
  nlohmann-json3-dev
  libopencv-imgproc-dev  # calibrate --register: dots found and captures registered (core and imgproc only)
  libopenmpi-dev openmpi-bin
  clang-format-14
  oclgrind  # scripts/test-oclgrind.sh: the kernels' tests under a second OpenCL implementation
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ "${#missing[@]}" -gt 0 ]; then
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  echo "holocl setup: installing ${missing[*]}" >&2
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
else
  echo "holocl setup: all packages present" >&2
fi
