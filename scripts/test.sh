#!/usr/bin/env bash
# scripts/test.sh [ctest flags...]
# Installs what is missing, builds, and runs the unit tests with ctest.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"

cd "$MVRL_BUILD"
ctest --output-on-failure -j "$MVRL_JOBS" "$@"
