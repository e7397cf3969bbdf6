#!/usr/bin/env bash
# The multi-view Pong model's two minibatch updates at the authors' sizes
# (experiments/configs/pong_model_benchmark.json, 2 threads): mvrl beside a
# lean plain-PyTorch reference of the same model
# (scripts/bench/python_pong_model.py, /usr/bin/python3 with Debian's
# python3-torch), run back to back, alternating. Each program also times a
# 1024x1024 float matrix product before and after, under its own thread
# settings, the yardstick for this shared machine's speed at that moment.
# Prints one row per run and the ratio of the medians.
#
#   scripts/bench/pong_model_python.sh [RUNS] [MINIBATCHES]     (default 2 runs, 2 timed minibatches each)
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
RUNS=${1:-2}
MB=${2:-2}
need_bin mvrl_pong_model
need_python torch
CONFIG=experiments/configs/pong_model_benchmark.json
echo "| run | program | prediction minibatch (s) | reconstruction minibatch (s) | GFLOP/s (prediction, reconstruction) | sgemm 1024 GFLOP/s before, after | share of sgemm | peak RSS (MiB) |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- |"
row() {  # run, program, result (benchmark.json, or the reference's stdout *.out), /usr/bin/time -v output
  "$PY" - "$1" "$2" "$3" "$4" <<'PYEOF'
import json, re, sys
run, prog, f, t = sys.argv[1:]
d = json.loads(open(f).read().strip().splitlines()[-1]) if f.endswith(".out") else json.load(open(f))
rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", open(t).read()).group(1)) / 1024
print("| %s | %s | %.2f | %.2f | %.0f, %.0f | %.0f, %.0f | %.2f, %.2f | %.0f |" % (
    run, prog, d["prediction_minibatch_s"], d["reconstruction_minibatch_s"], d["prediction_gflop_per_s"],
    d["reconstruction_gflop_per_s"], d["sgemm_1024_gflop_per_s_before"], d["sgemm_1024_gflop_per_s_after"],
    d["prediction_share_of_sgemm"], d["reconstruction_share_of_sgemm"], rss))
PYEOF
}
minibatch_sum() { "$PY" -c "import json,sys; t=open(sys.argv[1]).read().strip().splitlines()[-1] if sys.argv[1].endswith('.out') else open(sys.argv[1]).read(); d=json.loads(t); print(d['prediction_minibatch_s'] + d['reconstruction_minibatch_s'])" "$1"; }
# The training data first, so that no timed run's memory includes collecting it.
"$PY" -c "import json,sys; json.dump(json.load(open(sys.argv[1]))['data']['collect'], open(sys.argv[2], 'w'))" \
  "$CONFIG" "$TMP/collect.json"
"$BIN/mvrl_pong_collect" "$TMP/collect.json" --out "$TMP/collect" > "$TMP/collect.log" 2>&1 ||
  { cat "$TMP/collect.log" >&2; echo "collecting the benchmark's data failed" >&2; exit 1; }
for i in $(seq 1 "$RUNS"); do
  /usr/bin/time -v "$BIN/mvrl_pong_model" "$CONFIG" --set benchmark.minibatches="$MB" \
    --set data.file="$TMP/collect/dataset.mvds" --out "$TMP/mvrl_$i" > /dev/null 2> "$TMP/mv.time" ||
    { cat "$TMP/mv.time" >&2; echo "mvrl_pong_model failed (run $i)" >&2; exit 1; }
  row "$i" mvrl "$TMP/mvrl_$i/benchmark.json" "$TMP/mv.time"
  minibatch_sum "$TMP/mvrl_$i/benchmark.json" >> "$TMP/mv.s"
  /usr/bin/time -v "$PY" scripts/bench/python_pong_model.py --config "$CONFIG" --minibatches "$MB" > "$TMP/py.out" 2> "$TMP/py.time" ||
    { cat "$TMP/py.time" >&2; echo "the Python reference failed (run $i)" >&2; exit 1; }
  row "$i" "Python PyTorch" "$TMP/py.out" "$TMP/py.time"
  minibatch_sum "$TMP/py.out" >> "$TMP/py.s"
done
py=$(median "$TMP/py.s"); mv=$(median "$TMP/mv.s")
awk -v py="$py" -v mv="$mv" 'BEGIN {printf "\nmedian prediction + reconstruction minibatch: Python PyTorch %.2f s, mvrl %.2f s: Python / mvrl = %.2fx\n", py, mv, py / mv}'
