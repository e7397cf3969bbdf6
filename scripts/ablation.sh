#!/usr/bin/env bash
# Issue 19's ablation: each of the paper's forms on and off, for Cartpole
# MV-MB (table1.json, the paper's 0/1 reward) and Hopper MV-PT
# (hopper_mvpt.json at a quarter of the paper's budget).
#
#   scripts/ablation.sh mvmb|mvpt ROOT [--jobs N] [extra mvrl flags...]
#
# Writes ROOT/<variant>/ (one experiment each, seeds as below) and skips a
# variant whose summary.json exists, so a stopped ablation continues where
# it stopped (an MV-PT variant stopped halfway continues with --resume, an
# MV-MB one starts again). Then:
#   scripts/ablation_table.py ROOT
set -euo pipefail
what=${1:?mvmb or mvpt}; root=${2:?run root}; shift 2
bin=${MVRL_BIN:-build/bin}
case $what in
  mvmb) exe=$bin/mvrl_model_based; config=experiments/configs/table1.json; m=mv-mb
        base=(--set 'methods=["mv-mb"]' --set 'seeds=[0,1,2]' --set 'eval.views=[0,1]'
              --set 'results_markdown=""' --set mv-mb.diagnostic_horizon=20
              --set 'mv-mb.model.learner.objective="authors"')
        open_loop=15 ;;
  mvpt) exe=$bin/mvrl_policy_learning; config=experiments/configs/hopper_mvpt.json; m=mv-pt
        base=(--set 'seeds=[0,1,2]' --set total_interactions=245760
              --set 'mv-pt.model.learner.objective="authors"')
        open_loop=4 ;;
  *) echo "ablation.sh: the first argument is mvmb or mvpt, not '$what'" >&2; exit 2 ;;
esac
# variant name, then its overrides of the method's section. Every variant
# starts from the authors' objective with the config's other settings
# (corresponding L_H frames, one-step L_p, q(s | o)): "default" is that, each
# other variant changes one form, "paper" all four at once.
variants=(
  "default|"
  "lh_independent|$m.model.alignment_frames=\"independent\""
  "elbo|$m.model.learner.objective=\"elbo\""
  "elbo_filtering|$m.model.learner.objective=\"elbo\" $m.model.filtering_posterior=true"
  "open_loop_$open_loop|$m.model.learner.open_loop_horizon=$open_loop"
  "paper|$m.model.learner.objective=\"elbo\" $m.model.filtering_posterior=true $m.model.learner.open_loop_horizon=$open_loop"
)
mkdir -p "$root"
for v in "${variants[@]}"; do
  name=${v%%|*}; sets=()
  for s in ${v#*|}; do sets+=(--set "$s"); done
  out=$root/$name
  if [[ -f $out/summary.json ]]; then echo "== $name: done already"; continue; fi
  # mvrl_model_based has no --resume: a stopped MV-MB variant starts again.
  if [[ -f $out/config.json && $what == mvpt ]]; then
    cmd=("$exe" --resume "$out" "$@")
  else
    cmd=("$exe" "$config" "${base[@]}" "${sets[@]}" "$@" --out "$out")
    [[ -f $out/config.json ]] && cmd+=(--overwrite)
  fi
  echo "== $name: ${cmd[*]}"
  "${cmd[@]}" >> "$root/$name.log" 2>&1 ||
    { echo "== $name failed (exit $?), log: $root/$name.log" >&2; exit 1; }
done
