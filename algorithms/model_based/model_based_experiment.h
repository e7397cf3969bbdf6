// The pure model-based comparison of table 1 (paper section 5.2): for every
// method and seed, alternate "learn from `eval.every` more interactions"
// (training rollouts of at most 40 steps for the GP/MLP baselines) with test
// episodes, and record the interactions at the first evaluation whose mean
// test return reaches the threshold (CartPole-v0: 195). Prints a markdown
// table, mean +- std over seeds beside the paper's numbers, and (when
// "results_markdown" names a file) writes it into that file's table-1 section.
//
// Layout: runs/<name>/config.json, summary.json, table.md and
//         runs/<name>/<method>/seed_<s>/{config.json, scalars.csv, summary.json}
#pragma once

#include <string>
#include <vector>

#include "core/cli.h"

namespace mvrl {

int run_model_based(const ExperimentArgs& args);

// Replaces the text between "<!-- BEGIN id -->" and "<!-- END id -->" in
// `file` by `body` (the markers kept); appends the section when absent.
void write_markdown_section(const std::string& file, const std::string& id, const std::string& body);

}  // namespace mvrl
