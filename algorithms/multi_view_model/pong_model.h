// The Pong model-learning experiment (paper section 5.1, figures 3, 4, 6;
// appendix C.1), `mvrl_pong_model CONFIG`:
//   - one multi-view model per pair (Γo, partner), partners from
//     {transposed, hswapped, inverse, mirror}, trained with MultiViewLearner
//     on a Pong dataset (collected first when its file is missing);
//   - every `eval.every` iterations: L_t, L_pt, validation L_r and L_p on a
//     fixed held-out batch, per-dimension log-variance of q(s|o) per view and
//     |mu_o - mu_partner| per dimension;
//   - at the end: key elements, decoder analysis (figure 6), pictures (real /
//     same-view / cross-view reconstructions, predicted rollouts), figure 3;
//   - optionally the World Models baseline (one VAE on pooled views + an
//     MDN-RNN, no alignment) with the same log-variance analysis (figure 4c);
//   - optionally a benchmark of the minibatch costs instead of training.
//
// Layout: runs/<name>/{config.json, summary.json, plots/},
//         runs/<name>/<original-partner>/{config.json, scalars.csv,
//           checkpoints/, images/, plots/, summary.json},
//         runs/<name>/world_models/{scalars.csv, checkpoints/, plots/, summary.json}
#pragma once

#include "core/cli.h"

namespace mvrl {

// Returns the process exit code (0, or 130 after a stop request).
int run_pong_model(const ExperimentArgs& args);

}  // namespace mvrl
