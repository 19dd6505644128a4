#!/usr/bin/env bash
# Sets up a fresh machine, builds holocl and runs the whole test suite (the README's second command).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build build
# Kernel caches stay in the build tree (see test/CMakeLists.txt); two jobs for two cores.
ctest --test-dir build --output-on-failure -j 2
