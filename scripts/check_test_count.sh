#!/usr/bin/env bash
# scripts/check_test_count.sh [BUILD_DIR]
# Fails unless ctest has exactly one entry per TEST_CASE: the number of ctest
# entries, the number of test cases the test executable lists, and the number
# of TEST_CASE macros in tests/*.cpp must all be equal, and where the Python
# module is built, each tests/python/test_*.py must be one entry, as must each
# tests/install_*.cmake. A test name holding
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

# Python test files: one ctest entry each (python.<file>), when the module is built.
python_entries=$(cd "$build" && ctest -N | grep -cE 'Test +#[0-9]+: python\.' || true)
python_files=0
if ls "$build"/python/mvrl/_mvrl*.so > /dev/null 2>&1; then
  python_files=$(ls "$root"/tests/python/test_*.py | wc -l)
fi
# Install tests: one ctest entry (install.<name>) per tests/install_*.cmake.
install_entries=$(cd "$build" && ctest -N | grep -cE 'Test +#[0-9]+: install\.' || true)
install_files=$(ls "$root"/tests/install_*.cmake 2> /dev/null | wc -l)
catch_entries=$((ctest_entries - python_entries - install_entries))

echo "[mvrl] ctest entries: $ctest_entries ($python_entries Python files of $python_files, $install_entries install scripts of $install_files), listed test cases: $listed, TEST_CASEs in tests/: $in_source"
if [ "$catch_entries" != "$listed" ] || [ "$listed" != "$in_source" ] || [ "$python_entries" != "$python_files" ] ||
   [ "$install_entries" != "$install_files" ]; then
  echo "[mvrl] error: the counts differ: a test name holds ';', or a test file is not built or not in tests/CMakeLists.txt" >&2
  exit 1
fi
