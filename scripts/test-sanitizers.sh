#!/usr/bin/env bash
# Builds the library, CLI and tests with AddressSanitizer + UndefinedBehaviorSanitizer + LeakSanitizer (the `asan`
# preset of CMakePresets.json, into build-asan) and runs the test suite under them. Host code only: the OpenCL kernels
# run in the driver (PoCL) as usual. Leaks and undefined behaviour in third-party libraries are suppressed by name in
# test/sanitizers/*.supp; holocl's own code is never suppressed. Extra arguments go to ctest (e.g. -R test_faults).
#
#   scripts/test-sanitizers.sh              # everything but package_consumer (an install test, not host code)
#   HOLOCL_SANITIZER_JOBS=1 scripts/test-sanitizers.sh -R bad_inputs
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=${HOLOCL_SANITIZER_JOBS:-2}
t0=$(date +%s)
cmake --preset asan >/dev/null
# Seed the kernel caches from the normal build when it has them: entries are keyed by device, driver, build options
# and source, so they are valid here, and test_fft's clFFT bake (5 min on 2 cores) is not paid twice.
for c in kernel-cache pocl-cache clfft-cache; do
  if [ -d "build/$c" ] && [ ! -e "build-asan/$c" ]; then cp -a "build/$c" "build-asan/$c"; fi
done
cmake --build --preset asan -j "$jobs"
t1=$(date +%s)
status=0
ctest --preset asan -j "$jobs" "$@" || status=$?
# test_fft separately: the one check it turns off is for a bug inside clFFT (see the asan-clfft preset).
if [ $# -eq 0 ]; then ctest --preset asan-clfft || status=$?; fi
t2=$(date +%s)
echo "sanitizers: build $((t1 - t0)) s, tests $((t2 - t1)) s, on $(nproc) cores; ctest exit $status"
exit $status
