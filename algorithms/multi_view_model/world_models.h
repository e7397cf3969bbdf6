// The World Models baseline of paper figure 4c (spec: shared/specs/
// multi_view_model.md): the same conv VAE, trained on frames pooled from
// several views with no alignment term (L_r with free bits, Adam), then an
// MDN-RNN (models/mdn_rnn.h: LSTM 256, 5 Gaussians per dimension, sequences
// of 32, batch 16, RMSprop 1e-3) on its sampled latents; finally the same
// per-dimension log-variance analysis as the multi-view model, per view.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/config.h"
#include "envs/pong/dataset.h"

namespace mvrl {

struct WorldModelsOptions {
  std::vector<std::string> views{"original", "transposed"};
  int64_t vae_updates = 1000;
  int64_t vae_batch = 16, vae_length = 25;  // per view per update: vae_batch sequences of vae_length + 1 frames
  double vae_lr = 1e-4;
  double free_bits_per_dim = 0.5;
  int64_t rnn_updates = 500;
  int64_t rnn_batch = 16, rnn_length = 32;
  int64_t rnn_hidden = 256, mixtures = 5;
  double rnn_lr = 1e-3;
  int64_t checkpoint_every = 0;  // updates (VAE and RNN counted together)
  double checkpoint_minutes = 10;  // also whenever this much time has passed since the last (0: off)
};

// Every key optional; the caller finishes the reader.
WorldModelsOptions read_world_models_options(ConfigReader& c);

struct WorldModelsResult {
  json summary;
  bool stopped = false;
};

// What the baseline shares with the pair models of its experiment.
struct WorldModelsContext {
  std::shared_ptr<const pong::DatasetReader> train, validation;
  // eval_batch x (eval_length + 1) held-out frames per view feed the
  // log-variance analysis (key elements: mean log-variance below logvar_threshold).
  int64_t eval_batch = 16, eval_length = 10;
  uint64_t seed = 0;
  int64_t latent_dim = 32;
  double logvar_threshold = -1.0;
};

// Trains (or, with resume, continues) in `dir`.
WorldModelsResult run_world_models(const WorldModelsOptions& options, const WorldModelsContext& context,
                                   const std::string& dir, bool resume);

}  // namespace mvrl
