#!/usr/bin/env bash
# PPO on Pendulum-v1 with RLtools' default configuration, mvrl beside
# RLtools (rl-tools/rl-tools at the commit pinned in
# ../shared/bench/rltools/build.sh), run back to back, alternating, one
# thread each. Prints one row per run and the ratio of the medians.
#
#   scripts/bench/ppo_rltools.sh [RUNS]      (default 3)
#
# Environment: MVRL_BIN (default build/bin), RLTOOLS_MIRROR (a git directory
# holding rl-tools/rl-tools, for the first build of the reference; default
# /work/.mirror/rl-tools+rl-tools/repo), RLTOOLS_BENCH (the folder with
# build.sh; default ../shared/bench/rltools beside the repository).
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
RUNS=${1:-3}
BENCH=${RLTOOLS_BENCH:-../shared/bench/rltools}
export RLTOOLS_MIRROR=${RLTOOLS_MIRROR:-/work/.mirror/rl-tools+rl-tools/repo}
CONFIG=experiments/configs/pendulum_ppo_rltools.json
need_bin mvrl_policy_learning
[[ -f $BENCH/build.sh ]] || { echo "no $BENCH/build.sh (set RLTOOLS_BENCH)" >&2; exit 1; }
RLTOOLS=$(bash "$BENCH/build.sh" 2>/dev/null | tail -1)
[[ -x $RLTOOLS ]] || { echo "building RLtools failed: run bash $BENCH/build.sh to see why" >&2; exit 1; }
export OMP_NUM_THREADS=1
echo "| run | program | training loop (s) | process wall (s) | peak RSS (MiB) | final return |"
echo "| --- | --- | --- | --- | --- | --- |"
for i in $(seq 1 "$RUNS"); do
  /usr/bin/time -v "$RLTOOLS" > "$TMP/rl.out" 2> "$TMP/rl.time"
  rl_train=$(awk '/^Time:/ {sub(/s$/, "", $2); print $2}' "$TMP/rl.out")
  rl_ret=$(awk '/^Final return:/ {print $3}' "$TMP/rl.out")
  rl_wall=$(wall "$TMP/rl.time")
  rl_rss=$(rss "$TMP/rl.time")
  echo "| $i | RLtools | $rl_train | $rl_wall | $rl_rss | $rl_ret |"
  echo "$rl_train" >> "$TMP/rl.train"
  /usr/bin/time -v "$BIN/mvrl_policy_learning" "$CONFIG" --out "$TMP/mvrl_$i" > /dev/null 2> "$TMP/mv.time"
  read -r mv_train mv_ret < <(python3 - "$TMP/mvrl_$i/ppo/seed_0/summary.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print(f"{s['interactions'] / s['training_interactions_per_s']:.3f} {s['final_eval_return']['mean']:.1f}")
PY
)
  mv_wall=$(wall "$TMP/mv.time")
  mv_rss=$(rss "$TMP/mv.time")
  echo "| $i | mvrl | $mv_train | $mv_wall | $mv_rss | $mv_ret |"
  echo "$mv_train" >> "$TMP/mv.train"
done
rl=$(median "$TMP/rl.train"); mv=$(median "$TMP/mv.train")
awk -v rl="$rl" -v mv="$mv" 'BEGIN {printf "\nmedian training loop: RLtools %.3f s, mvrl %.3f s: mvrl / RLtools = %.2fx\n", rl, mv, mv / rl}'
echo "(RLtools' final return is over 1000 episodes of its own evaluation; mvrl's over the config's 1000 test episodes)"
