#!/usr/bin/env bash
# RACECAR's solver sweeps against upstream's recorded trajectories and their
# cost (docs/benchmarks.md, "RACECAR's solver"). Builds mvrl first.
#   scripts/bench/racecar_solver.sh [--iterations 50,30,10] [--bench-steps N]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/../setup.sh"
exec /usr/bin/python3 "$MVRL_ROOT/scripts/bench/racecar_solver.py" "$MVRL_BUILD/bin/mvrl_env" "$@"
