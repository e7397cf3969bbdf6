// The settings every MV-PT variant shares (PPO: mv_pt_trainer.cpp, DDPG+HER
// for goal tasks: mv_pt_ddpg_her_trainer.cpp): the random rollouts, the
// learned model and how the policy reads its latent.
#pragma once

#include <cstdint>
#include <string>

#include "algorithms/mv_pt/latent_model.h"
#include "core/config.h"
#include "envs/registry.h"

namespace mvrl {

struct MvPtSettings {
  int64_t random_rollouts = 20;  // episodes with the policy view
  int64_t target_rollouts = -1;  // episodes with the other views (-1: random_rollouts)
  int64_t policy_view = 0;
  int64_t pretrain_iterations = 100;  // learner iterations on the random rollouts
  int64_t model_iterations = 2;       // learner iterations after each policy iteration
  // What the policy trains on: the posterior mean of s_t, or a draw from
  // q(s_t | o_t) (the policy then sees the encoder's uncertainty, which covers
  // part of the gap between two views' encoders). Test episodes use the mean.
  std::string policy_latent = "sample";
  LatentModelOptions model;

  int64_t other_rollouts() const { return target_rollouts < 0 ? random_rollouts : target_rollouts; }
  bool sample_latent() const { return policy_latent == "sample"; }
};

// Reads the keys above from an MV-PT method section (the caller reads the
// policy learner's subsection and finishes the reader); checks that the env
// schedule lets the policy train in one view.
MvPtSettings read_mv_pt_settings(ConfigReader& section, const EnvConfig& env);

}  // namespace mvrl
