#!/usr/bin/env bash
# scripts/run.sh [CONFIG] [experiment flags...]
# Installs what is missing, builds, and runs an experiment (default: the
# quickstart). Results land in runs/<name>/.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"

config="${1:-$MVRL_ROOT/experiments/configs/quickstart.json}"
[ $# -gt 0 ] && shift
# Resolve the config before moving to the repository root (where runs/ goes).
if [ -f "$config" ]; then config="$(realpath "$config")"; fi
cd "$MVRL_ROOT"
exec "$MVRL_BUILD/bin/mvrl_policy_learning" "$config" "$@"
