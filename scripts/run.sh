#!/usr/bin/env bash
# Sets up a fresh machine, builds holocl and runs the main job (the README's first command).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build build
export HOLOCL_CACHE_DIR="${HOLOCL_CACHE_DIR:-$PWD/build/kernel-cache}"
export POCL_CACHE_DIR="${POCL_CACHE_DIR:-$PWD/build/pocl-cache}"
build/bindings/cli/holocl info
build/bindings/cli/holocl selftest
