// DDPG + hindsight experience replay settings. Defaults: the paper's table
// (appendix, "Hyperparameters for DDPG and Hindsight Experience Replay"),
// which are OpenAI Baselines' HER defaults; the rest follow Baselines too.
#pragma once

#include <string>
#include <vector>

#include "core/config.h"
#include "models/activation.h"

namespace mvrl {

// Where a relabelled goal comes from: an achieved goal later in the same
// episode (future), its last (final), any of its steps (episode); none: no relabelling.
enum class HerStrategy { kFuture, kFinal, kEpisode, kNone };
inline const std::vector<std::pair<std::string, HerStrategy>>& her_strategy_names() {
  static const std::vector<std::pair<std::string, HerStrategy>> names{
      {"future", HerStrategy::kFuture}, {"final", HerStrategy::kFinal}, {"episode", HerStrategy::kEpisode},
      {"none", HerStrategy::kNone}};
  return names;
}

struct DdpgHerConfig {
  // One cycle: every one of `rollouts` envs steps `steps_per_cycle` times
  // (0 = the env's episode length, as Baselines' fixed-length rollouts), then
  // `batches` updates, then one Polyak update of the target networks.
  int64_t rollouts = 2;         // num-rollouts-per-mpi
  int64_t steps_per_cycle = 0;
  int64_t batches = 40;         // "training batch size": updates per cycle
  int64_t batch_size = 256;     // "sample batch size"
  int64_t cycles = 50;          // cycles per epoch: the training-log period
  double gamma = 0.98;
  double clip_return = 50;      // targets clipped to [-clip_return, 0] (rewards are <= 0)
  double actor_lr = 1e-3, critic_lr = 1e-3;
  double polyak = 0.95;         // target <- polyak * target + (1 - polyak) * online
  double action_l2 = 1.0;       // penalty on the actor's (tanh) actions
  double clip_range = 5;        // normalised inputs clipped to +-clip_range
  double clip_obs = 200;        // raw observations and goals clipped to +-clip_obs
  double norm_eps = 0.01;       // normaliser std floor (as sqrt(var + eps^2))
  double noise_eps = 0.2;       // Gaussian exploration noise std (actions in [-1, 1])
  double random_eps = 0.3;      // probability of a uniformly random action
  int64_t buffer_size = 1000000;  // transitions
  HerStrategy replay_strategy = HerStrategy::kFuture;
  int64_t replay_k = 4;         // relabelled : original = k : 1
  std::vector<int64_t> hidden{256, 256, 256};
  Activation activation = Activation::kRelu;
};

DdpgHerConfig read_ddpg_her_config(ConfigReader& c);

}  // namespace mvrl
