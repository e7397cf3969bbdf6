#!/usr/bin/env bash
# VecEnv throughput on Cartpole with the paper's two views, against the
# single env it batches: owned results (new tensors per step, VecEnv::step)
# and the in-place buffers a rollout reads (VecEnv::step_in_place), for 1,
# 4 and 64 envs on one thread. Prints steps/s and the ratios.
#
#   scripts/bench/vec_env.sh [ENV] [STEPS]     (default cartpole 1000000)
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
ENV=${1:-cartpole}
STEPS=${2:-1000000}
need_bin mvrl_env
echo "| env | envs | single env (steps/s) | multi-view env, 2 views | VecEnv owned | VecEnv in place | in place / owned | in place / single env | peak RSS (MiB) |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
for n in 1 4 64; do
  out=$( { /usr/bin/time -f "%M" "$BIN/mvrl_env" bench --env "$ENV" --num-envs "$n" --steps "$STEPS" --threads 1; } 2>&1 )
  python3 - "$ENV" "$n" "$out" <<'PY'
import json, sys
env, n, out = sys.argv[1], sys.argv[2], sys.argv[3].strip().splitlines()
r = json.loads(out[0]); rss = int(out[-1]) / 1024
v = r["vec_env"]
print(f"| {env} | {n} | {r['single_env_steps_per_s']:,.0f} | {r['multi_view_env_steps_per_s']:,.0f} | "
      f"{v['steps_per_s']:,.0f} | {v['in_place_steps_per_s']:,.0f} | {v['in_place_steps_per_s'] / v['steps_per_s']:.1f}x | "
      f"{v['in_place_steps_per_s'] / r['single_env_steps_per_s']:.2f} | {rss:.0f} |")
PY
done
