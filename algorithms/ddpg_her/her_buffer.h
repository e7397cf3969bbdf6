// The replay buffer of DDPG + HER: whole episodes stored transition by
// transition in a ring, sampled uniformly over transitions, and relabelled
// with hindsight goals (Andrychowicz et al. 2017; Baselines' her_sampler):
// with probability 1 - 1/(1 + k) a transition's goal is replaced by a goal it
// achieved later in the same episode ("future"), at the episode's end
// ("final"), or anywhere in it ("episode"); the reward is then recomputed by
// the env's compute_reward on the new goal.
#pragma once

#include <string>

#include <torch/torch.h>

#include "algorithms/ddpg_her/ddpg_her_config.h"
#include "core/checkpoint.h"
#include "envs/goal_env.h"

namespace mvrl {

// Rows of one episode, time-major: obs/obs_next [T, O], achieved/achieved_next/goal [T, G], action [T, A].
struct HerEpisode {
  torch::Tensor obs, obs_next, achieved, achieved_next, goal, action;
};

struct HerBatch {
  torch::Tensor obs, obs_next, achieved_next, goal, action, reward;  // reward [B]
  torch::Tensor relabelled;   // bool [B]
  torch::Tensor goal_source;  // int64 [B]: the stored transition whose achieved_next became the goal, -1 if none
  torch::Tensor index;        // int64 [B]: the sampled transitions (absolute indices)
};

class HerReplayBuffer {
 public:
  HerReplayBuffer(int64_t capacity, int64_t obs_dim, int64_t goal_dim, int64_t action_dim);

  void store_episode(const HerEpisode& e);
  int64_t size() const { return std::min(total_, capacity_); }
  int64_t stored_total() const { return total_; }  // transitions ever stored
  int64_t obs_dim() const { return obs_dim_; }
  // Absolute [start, end) of the episode holding transition `index`.
  std::pair<int64_t, int64_t> episode_of(int64_t index) const;

  // Draws from `generator` (DDPG+HER passes its own; default: torch's default generator).
  // `generator`: whose numbers pick the rows and goals (default: torch's default generator).
  HerBatch sample(int64_t batch, HerStrategy strategy, int64_t replay_k, const GoalEnv& env,
                  c10::optional<at::Generator> generator = c10::nullopt) const;

  void save(CheckpointWriter& ckpt, const std::string& prefix) const;
  void load(CheckpointReader& ckpt, const std::string& prefix);

 private:
  torch::Tensor slots(const torch::Tensor& absolute) const { return absolute.remainder(capacity_); }

  int64_t capacity_, obs_dim_, goal_dim_, action_dim_;
  torch::Tensor obs_, obs_next_, achieved_, achieved_next_, goal_, action_;
  torch::Tensor ep_start_, ep_end_;  // int64 [C], absolute indices
  int64_t total_ = 0;
};

}  // namespace mvrl
