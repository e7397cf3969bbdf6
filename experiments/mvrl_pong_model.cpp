// mvrl_pong_model CONFIG [--set a.b=v]... [--out DIR] [--resume RUN_DIR]
// The paper's Pong model-learning experiments (section 5.1, figures 3, 4, 6):
// pairwise multi-view models Γo-{Γt, Γh, Γc, Γm}, their analyses and pictures,
// and the World Models baseline; or, with "benchmark", the minibatch costs.
#include "algorithms/multi_view_model/pong_model.h"

namespace {

const char* kUsage = "usage: mvrl_pong_model CONFIG.json [--set KEY.PATH=VALUE]... [--out RUN_DIR [--overwrite]] [--resume RUN_DIR] [--check] [--jobs N]\n"
    "  --jobs N   run the view pairs (and World Models) as N processes at a time (each with the config's \"threads\")";

int body(int argc, char** argv) { return mvrl::run_pong_model(mvrl::parse_experiment_args(argc, argv, kUsage, /*parallel_runs=*/true)); }

}  // namespace

int main(int argc, char** argv) { return mvrl::run_main("mvrl_pong_model", body, argc, argv); }
