#!/usr/bin/env bash
# scripts/sanitize.sh [ctest flags...]
# Builds mvrl with AddressSanitizer + UndefinedBehaviorSanitizer
# (-DMVRL_SANITIZE=ON) in its own build directory (build-sanitize/, or
# $MVRL_SANITIZE_BUILD) and runs the whole unit suite under them. Any
# memory error or undefined behaviour in mvrl's code fails its test.
# LibTorch and the other libraries are not instrumented.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${MVRL_SANITIZE_BUILD:-$root/build-sanitize}"
jobs="${MVRL_JOBS:-$(nproc)}"

if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMVRL_SANITIZE=ON
fi
start=$(date +%s)
cmake --build "$build" -j "$jobs"
built=$(date +%s)

# Leak checking stays off: LibTorch's and OpenBLAS's process-lifetime
# allocations are reported as leaks. halt_on_error makes a report fail the test.
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=0:halt_on_error=1:abort_on_error=1:detect_odr_violation=0}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
cd "$build"
status=0
ctest --output-on-failure --no-tests=error -j "$jobs" --timeout 1500 "$@" || status=$?
end=$(date +%s)
echo "[mvrl] sanitize: build $((built - start)) s, tests $((end - built)) s, status $status"
exit $status
