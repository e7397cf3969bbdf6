// The policy-learning experiment (the paper's figure 5 protocol): for every
// method and seed, train, and every `eval.every` interactions run test
// episodes in every view; log eval/return/<view> and eval/return/mean
// against environment interactions; checkpoint; plot all runs together.
//
// Layout: runs/<name>/config.json, runs/<name>/summary.json,
//         runs/<name>/plots/*.png, runs/<name>/<method>/seed_<s>/{config.json,
//         scalars.csv, checkpoints/, plots/, summary.json}
#pragma once

#include "core/cli.h"

namespace mvrl {

// Returns the process exit code (0, or 130 after a stop request).
int run_policy_learning(const ExperimentArgs& args);

}  // namespace mvrl
