#!/usr/bin/env bash
# Bounded libFuzzer runs of holocl's readers of untrusted input (test/fuzz/targets.hpp): optics JSON, pupil strings,
# phase/image EXR, light-field EXR, PNG, the import's view images (PNG/JPEG/EXR), PFM maps and view-name patterns.
# Builds test/fuzz with clang + ASan/UBSan into build-fuzz (or $HOLOCL_FUZZ_BUILD), then runs each harness for
# SECONDS (default 30) from a copy of its committed seed corpus.
#
#   scripts/fuzz.sh [SECONDS] [TARGET...]      e.g. scripts/fuzz.sh 60 exr_lightfield png_file
#
# A crash, sanitizer report, leak, timeout or out-of-memory leaves its input in build-fuzz/artifacts/<target>/ and
# makes the script exit 1. Turn each into a regression: copy it to test/fuzz/regressions/<target>/ (test_fuzz_corpus
# replays that folder in the normal build), fix the reader, and rerun.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-30}
shift || true
all=(optics_json pupil_text exr_image exr_lightfield png_file view_image pfm_file view_pattern)
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=("${all[@]}")
build=${HOLOCL_FUZZ_BUILD:-build-fuzz}
cc=$(command -v clang-14 || command -v clang)
cxx=$(command -v clang++-14 || command -v clang++)
jobs=${HOLOCL_FUZZ_JOBS:-2}

if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S test/fuzz -B "$build" -G Ninja -DCMAKE_C_COMPILER="$cc" -DCMAKE_CXX_COMPILER="$cxx" >/dev/null
fi
cmake --build "$build" -j "$jobs" --target make_seeds $(printf 'fuzz_%s ' "${targets[@]}")

# Kernel caches are not touched (the readers need no device), but keep any stray ones in the build tree.
export HOLOCL_CACHE_DIR=$PWD/$build/kernel-cache POCL_CACHE_DIR=$PWD/$build/pocl-cache
export TMPDIR=$PWD/$build/tmp
mkdir -p "$TMPDIR"
# OpenEXR's worker pool and libpng keep process-lifetime allocations; ours must not leak (detect_leaks stays on).
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}

status=0
total=0
summary=()
for t in "${targets[@]}"; do
  corpus=$build/corpus/$t
  artifacts=$build/artifacts/$t
  mkdir -p "$corpus" "$artifacts"
  cp -n test/fuzz/corpus/"$t"/* "$corpus"/ 2>/dev/null || true
  [ -d test/fuzz/regressions/"$t" ] && cp -n test/fuzz/regressions/"$t"/* "$corpus"/ 2>/dev/null || true
  dict=()
  [ -f test/fuzz/"$t".dict ] && dict=(-dict=test/fuzz/"$t".dict)
  log=$build/$t.log
  start=$(date +%s)
  # -rss_limit_mb/-malloc_limit_mb: an input that makes a reader allocate over 1 GiB is a finding (a header
  # declaring gigapixels must be refused before the allocation). -timeout: 10 s on one input is a hang.
  if "$build/fuzz_$t" "${dict[@]}" -max_total_time="$seconds" -rss_limit_mb=2048 -malloc_limit_mb=1024 -timeout=10 \
      -max_len=65536 -print_final_stats=1 -artifact_prefix="$artifacts/" "$corpus" >"$log" 2>&1; then
    result=ok
  else
    result="FOUND (see $log, inputs in $artifacts/)"
    status=1
  fi
  end=$(date +%s)
  total=$((total + end - start))
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*' || echo "?")
  summary+=("$(printf '%-15s %4ss %9s execs  cov %5s  %s' "$t" "$((end - start))" "$runs" "$cov" "$result")")
done
printf '%s\n' "${summary[@]}"
echo "fuzzed ${#targets[@]} target(s) for ${total} s in all"
exit $status
