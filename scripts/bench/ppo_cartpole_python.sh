#!/usr/bin/env bash
# PPO on CartPole-v1 with CleanRL's configuration: mvrl
# (experiments/configs/cartpole_ppo_small.json) beside a lean PPO in plain
# Python PyTorch (scripts/bench/python_ppo_cartpole.py, /usr/bin/python3 with
# Debian's python3-torch), run back to back, alternating, one thread each.
# Prints one row per run and the ratio of the medians.
#
#   scripts/bench/ppo_cartpole_python.sh [RUNS]      (default 3)
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
RUNS=${1:-3}
need_bin mvrl_policy_learning
need_python torch numpy
export OMP_NUM_THREADS=1
echo "| run | program | interactions/s (training) | process wall (s) | peak RSS (MiB) | return |"
echo "| --- | --- | --- | --- | --- | --- |"
for i in $(seq 1 "$RUNS"); do
  /usr/bin/time -v "$PY" scripts/bench/python_ppo_cartpole.py --steps 100000 --seed "$i" > "$TMP/py.out" 2> "$TMP/py.time"
  read -r py_ips py_ret < <("$PY" -c "import json,sys; d=json.load(open(sys.argv[1])); print(d['interactions_per_s'], d['last_20_episodes_return'])" "$TMP/py.out")
  echo "| $i | Python PyTorch | $py_ips | $(wall "$TMP/py.time") | $(rss "$TMP/py.time") | $py_ret (last 20 training episodes) |"
  echo "$py_ips" >> "$TMP/py.ips"
  /usr/bin/time -v "$BIN/mvrl_policy_learning" experiments/configs/cartpole_ppo_small.json --set "seeds=[$i]" \
    --out "$TMP/mvrl_$i" > /dev/null 2> "$TMP/mv.time"
  read -r mv_ips mv_ret < <("$PY" -c "import json,sys; d=json.load(open(sys.argv[1])); print(round(d['training_interactions_per_s']), round(d['final_eval_return']['mean'], 1))" "$TMP/mvrl_$i/ppo/seed_$i/summary.json")
  echo "| $i | mvrl | $mv_ips | $(wall "$TMP/mv.time") | $(rss "$TMP/mv.time") | $mv_ret (final test episode) |"
  echo "$mv_ips" >> "$TMP/mv.ips"
done
py=$(median "$TMP/py.ips"); mv=$(median "$TMP/mv.ips")
awk -v py="$py" -v mv="$mv" 'BEGIN {printf "\nmedian interactions/s: Python PyTorch %d, mvrl %d: mvrl / Python = %.1fx\n", py, mv, mv / py}'
