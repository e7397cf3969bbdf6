// mvrl_model_based CONFIG [--set a.b=v]... [--out DIR]
// The paper's pure model-based comparison on Cartpole (table 1): interactions
// until success for every method in the config's "methods", over its "seeds".
#include "algorithms/model_based/model_based_experiment.h"

namespace {

const char* kUsage = "usage: mvrl_model_based CONFIG.json [--set KEY.PATH=VALUE]... [--out RUN_DIR [--overwrite]] [--check]";

int body(int argc, char** argv) { return mvrl::run_model_based(mvrl::parse_experiment_args(argc, argv, kUsage)); }

}  // namespace

int main(int argc, char** argv) { return mvrl::run_main("mvrl_model_based", body, argc, argv); }
