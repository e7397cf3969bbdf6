// mvrl_policy_learning CONFIG [--set a.b=v]... [--out DIR] [--resume RUN_DIR] [--jobs N]
// The paper's policy-learning comparison (figure 5): every method in the
// config's "methods", over its "seeds", evaluated in every view.
#include "algorithms/policy_learning.h"

namespace {

const char* kUsage = "usage: mvrl_policy_learning CONFIG.json [--set KEY.PATH=VALUE]... [--out RUN_DIR [--overwrite]] [--resume RUN_DIR] [--check] [--jobs N]\n"
    "  --jobs N   run the config's methods x seeds as N processes at a time (each with the config's \"threads\")";

int body(int argc, char** argv) {
  return mvrl::run_policy_learning(mvrl::parse_experiment_args(argc, argv, kUsage, /*parallel_runs=*/true));
}

}  // namespace

int main(int argc, char** argv) { return mvrl::run_main("mvrl_policy_learning", body, argc, argv); }
