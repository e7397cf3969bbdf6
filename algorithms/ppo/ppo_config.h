// PPO hyperparameters. Defaults follow the paper's PPO table where it gives
// one (gamma 0.99, lambda 0.95, Adam 3e-4, value coefficient 0.5, entropy 0);
// its "clipping parameter 1e-5" cannot be a PPO clip range and is taken as
// Adam's epsilon, with clip 0.2 (see docs/algorithms.md).
#pragma once

#include <string>
#include <vector>

#include "core/config.h"
#include "models/activation.h"

namespace mvrl {

struct PpoConfig {
  int64_t num_envs = 1;       // actors per agent
  int64_t horizon = 2048;     // steps per actor per rollout
  int64_t epochs = 10;
  int64_t minibatch_size = 64;  // transitions (recurrent: rounded to whole sequences)
  double lr = 3e-4;
  double adam_eps = 1e-5;
  bool anneal_lr = true;
  double gamma = 0.99;
  double gae_lambda = 0.95;
  double clip = 0.2;
  bool clip_value_loss = false;
  double value_coef = 0.5;
  double entropy_coef = 0.0;
  bool normalize_advantages = true;
  double max_grad_norm = 0.5;
  double target_kl = 0.0;  // stop an update's epochs early past this KL (0: off)
  bool normalize_observations = true;
  double obs_clip = 10.0;
  // Network.
  std::vector<int64_t> hidden{64, 64};
  Activation activation = Activation::kTanh;
  bool shared_trunk = false;
  double init_log_std = 0.0;
  bool state_dependent_std = false;
  // Recurrent policy and baseline over the history (paper section 3.1).
  bool recurrent = false;
  int64_t lstm_hidden = 64;
  int64_t bptt = 32;  // sequence length for truncated backpropagation through time
  // Hand-written loss gradient for MLP actor-critics on the CPU
  // (ppo_fused.h; the same maths, no autograd graph); false: autograd always.
  // read_ppo_config resolves a request the fused path cannot meet to false
  // and says why in fused_unsupported, so the run's config.json names the
  // path it used.
  bool fused_update = true;
  std::string fused_unsupported;  // not a config key
};

// A minibatch's advantage normalisation computed elsewhere: data-parallel
// ranks each hold a shard of the minibatch, and normalise with the whole
// minibatch's mean and (unbiased) standard deviation, merged over ranks.
// adv -> (adv - mean) * scale, scale = 1 / (std + 1e-8).
struct AdvantageNorm {
  double mean = 0;
  double scale = 1;
};

// Why the fused path (ppo_fused.h) cannot run `config` on `device` ("" when
// it can): recurrent, shared trunk, state-dependent std, an activation other
// than tanh and relu, no hidden layer, or a device other than the CPU.
std::string fused_ppo_unsupported(const PpoConfig& config, const std::string& device = "cpu");

// "fused (hand-written gradients)" or "autograd (...why...)", for the run's log.
std::string describe_update_path(const PpoConfig& config);

// Reads the PPO keys of a method section (the caller reads its own keys and
// finishes it). Needs init_runtime() first: the fused path is CPU-only.
PpoConfig read_ppo_config(ConfigReader& c);

}  // namespace mvrl
