#!/usr/bin/env bash
# Sets up a fresh machine, builds holocl and runs the main job (the README's first command): SLFH on the
# built-in scene `layers`, about 5 minutes on 2 cores, then says where the pictures are.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build build --target holocl_cli
export HOLOCL_CACHE_DIR="${HOLOCL_CACHE_DIR:-$PWD/build/kernel-cache}"
export POCL_CACHE_DIR="${POCL_CACHE_DIR:-$PWD/build/pocl-cache}"
export CLFFT_CACHE_PATH="${CLFFT_CACHE_PATH:-$PWD/build/clfft-cache}"
OUT="${1:-out/layers}"
build/bindings/cli/holocl info
build/bindings/cli/holocl optimize --builtin layers --size 540x960 --views 7 --method slfh \
  --iterations 500 --pupils 4 --seed 1 --out "$OUT"
echo
echo "Pictures: $OUT/views.png (targets beside simulated views, per pupil family) and $OUT/convergence.png;"
echo "SLM drive images: $OUT/slm_R.png, slm_G.png, slm_B.png; numbers: $OUT/metrics.json, $OUT/convergence.csv."
