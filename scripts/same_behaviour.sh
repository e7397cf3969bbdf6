#!/usr/bin/env bash
# Runs issue 20's five behaviour checks with two builds and compares their
# scalars.csv files, wall time aside (docs/architecture.md, "Refactors
# checked against behaviour"):
#
#   scripts/same_behaviour.sh OLD_BIN OLD_CONFIGS NEW_BIN NEW_CONFIGS OUT [--set k=v for the new build...]
#
# OLD_BIN / NEW_BIN hold mvrl_policy_learning, mvrl_model_based and
# mvrl_pong_model; *_CONFIGS are the experiments/configs folders of the
# same commits (a binary older than 1f49469 cannot read section-level
# `extends`). Extra --set flags go to the new build only. Prints "same" or "DIFFER" per file; exits 1 if any differs or is missing.
set -uo pipefail
# Absolute paths: the Pong run works inside OUT.
old_bin=$(cd "${1:?OLD_BIN}" && pwd); old_cfg=$(cd "${2:?OLD_CONFIGS}" && pwd)
new_bin=$(cd "${3:?NEW_BIN}" && pwd); new_cfg=$(cd "${4:?NEW_CONFIGS}" && pwd); out=$(mkdir -p "${5:?OUT}" && cd "$5" && pwd)
shift 5
pong=(--set threads=1 --set iterations=4 --set 'partners=["transposed"]' --set eval.every=2
      --set checkpoint_every=2 --set world_models.vae_updates=20 --set world_models.rnn_updates=6
      --set world_models.checkpoint_every=10)
for side in old new; do
  if [ $side = old ]; then b=$old_bin; c=$old_cfg; pt=(); mb=(); pm=(); user=()
  else
    # The one intended change since the last full comparison (da71b15): the
    # new build runs the model's memory through torch's LSTM, as the old one does.
    b=$new_bin; c=$new_cfg; user=("$@")
    pt=(--set mv-pt.model.fused_memory=false); mb=(--set mv-mb.model.fused_memory=false); pm=(--set model.fused_memory=false)
  fi
  o=$out/$side
  echo "[$side] quickstart, cartpole_ppo, parking_ddpg_quick, table1_quick, pong_model_quick -> $o"
  "$b/mvrl_policy_learning" "$c/quickstart.json" --set plot=false "${pt[@]}" "${user[@]}" --out "$o/quickstart" > "$o.quickstart.log" 2>&1
  "$b/mvrl_policy_learning" "$c/cartpole_ppo.json" --set plot=false --set 'seeds=[0]' "${user[@]}" --out "$o/cartpole_ppo" > "$o.cartpole_ppo.log" 2>&1
  "$b/mvrl_policy_learning" "$c/parking_ddpg_quick.json" --set plot=false "${user[@]}" --out "$o/parking_ddpg_quick" > "$o.parking.log" 2>&1
  "$b/mvrl_model_based" "$c/table1_quick.json" "${mb[@]}" "${user[@]}" --out "$o/table1_quick" > "$o.table1.log" 2>&1
  # The Pong datasets are collected into runs/ of the working directory, once.
  (cd "$out" && "$b/mvrl_pong_model" "$c/pong_model_quick.json" "${pong[@]}" "${pm[@]}" "${user[@]}" --out "$o/pong_quick" > "$o.pong_quick.log" 2>&1)
done
status=0
for r in quickstart cartpole_ppo parking_ddpg_quick table1_quick pong_quick; do
  files=$(cd "$out/old/$r" 2>/dev/null && find . -name scalars.csv | sort)
  if [ -z "$files" ]; then echo "MISSING $r (see $out/old.*.log)"; status=1; continue; fi
  for f in $files; do
    if [ -s "$out/new/$r/$f" ] && cmp -s <(cut -d, -f2- "$out/old/$r/$f") <(cut -d, -f2- "$out/new/$r/$f"); then
      echo "same   $r $f"
    else
      echo "DIFFER $r $f"; status=1
    fi
  done
done
exit $status
