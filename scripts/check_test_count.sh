#!/usr/bin/env bash
# scripts/check_test_count.sh [BUILD_DIR]
# Fails unless ctest has exactly one entry per TEST_CASE: the number of ctest
# entries, the number of test cases the test executable lists, and the number
# of TEST_CASE macros in tests/*.cpp must all be equal. A test name holding
# `;` is split by CMake into entries that run nothing; a test file missing
# from tests/CMakeLists.txt is listed by nothing.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-${MVRL_BUILD:-$root/build}}"

ctest_entries=$(cd "$build" && ctest -N | sed -n 's/^Total Tests: \([0-9]*\)$/\1/p')
# Catch2 2.x exits with the number of tests listed, so the status is not checked.
names=$("$build/bin/mvrl_tests" --list-test-names-only || true)
listed=$(printf '%s\n' "$names" | grep -c .)
# Counts the TEST_CASE( and TEST_CASE_METHOD( macros at the start of a line.
in_source=$(cat "$root"/tests/*.cpp | grep -cE '^\s*(TEST_CASE|TEST_CASE_METHOD)\(')

echo "[mvrl] ctest entries: $ctest_entries, listed test cases: $listed, TEST_CASEs in tests/: $in_source"
if [ "$ctest_entries" != "$listed" ] || [ "$listed" != "$in_source" ]; then
  echo "[mvrl] error: the counts differ: a test name holds ';', or a test file is not built" >&2
  exit 1
fi
