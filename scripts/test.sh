#!/usr/bin/env bash
# scripts/test.sh [ctest flags...]
# Installs what is missing, builds, and runs the unit tests with ctest; then
# checks that ctest has one entry per TEST_CASE (scripts/check_test_count.sh).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"

cd "$MVRL_BUILD"
# The tests' scratch directories (TMPDIR, tests/CMakeLists.txt) from the last run.
rm -rf "$MVRL_BUILD/test_tmp" && mkdir -p "$MVRL_BUILD/test_tmp"
ctest --output-on-failure --no-tests=error -j "$MVRL_JOBS" "$@"
"$MVRL_ROOT/scripts/check_test_count.sh" "$MVRL_BUILD"
