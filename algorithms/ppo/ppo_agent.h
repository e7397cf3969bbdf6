// One PPO agent: an actor-critic, its optimiser and observation normaliser,
// and the VecEnv it collects from. iterate() is one PPO iteration: a rollout
// of `horizon` steps on every actor without gradients, GAE, then `epochs`
// passes of minibatch updates of the clipped objective. It reads top to
// bottom in ppo_agent.cpp.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>

#include "algorithms/agent.h"
#include "algorithms/flat_adam.h"
#include "algorithms/policy.h"
#include "algorithms/obs_adapter.h"
#include "algorithms/ppo/ppo_config.h"
#include "algorithms/ppo/ppo_fused.h"
#include "core/checkpoint.h"
#include "core/distributed.h"
#include "core/scalars.h"
#include "models/actor_critic.h"
#include "models/normalizer.h"

namespace mvrl {

class PpoAgent;

// The agent's policy for test episodes: its own recurrent state, no
// normaliser updates.
class PpoPolicy : public Policy {
 public:
  explicit PpoPolicy(PpoAgent& agent) : agent_(agent) {}
  torch::Tensor act(const VecObs& obs, bool deterministic) override;
  void episode_start(const torch::Tensor& starts) override;
  void to_script(PolicyScript& script) override;  // feed-forward networks on one view or all views

 private:
  PpoAgent& agent_;
  RecurrentState state_;
};

struct PpoStats {
  std::map<std::string, double> values;  // policy_loss, value_loss, entropy, approx_kl, ...
};

// One minibatch of a rollout, row-aligned: actions, and the rollout's
// log-probs, values, (raw) advantages and returns.
struct PpoMinibatch {
  torch::Tensor actions, old_log_probs, old_values, advantages, returns;
};

// PPO's minibatch loss, the one definition both update paths follow: the
// clipped surrogate on per-minibatch normalised advantages, the (optionally
// clipped) value loss and the entropy bonus, for the new distribution and
// values of the minibatch's rows. Adds policy_loss, value_loss, entropy,
// approx_kl and clip_fraction to `acc`. The autograd path differentiates it;
// FusedPpo::loss_and_grad (ppo_fused.h) computes it and its gradient by hand,
// and tests/test_ppo_fused.cpp checks one against the other.
// `norm`: the advantage normalisation to use instead of the minibatch's own
// (a data-parallel rank's shard, AdvantageNorm in ppo_config.h).
torch::Tensor ppo_minibatch_loss(const ActionDist& dist, const torch::Tensor& values, const PpoMinibatch& mb,
                                 const PpoConfig& config, std::map<std::string, double>& acc,
                                 const AdvantageNorm* norm = nullptr);

class PpoAgent : public Agent {
 public:
  // `tag` prefixes this agent's scalars ("train/" or "train/<view>/").
  PpoAgent(const PpoConfig& config, ObservationAdapter adapter, std::unique_ptr<VecEnv> env,
           int64_t total_interactions, std::string tag, uint64_t seed);

  // One rollout plus one update; logs train/* at `step_base` + its interactions.
  // Returns the environment interactions it used.
  int64_t iterate(ScalarWriter& log, int64_t step_base) override;
  int64_t interactions() const override { return updates_ * interactions_per_iteration(); }

  // Called after every rollout step with the observation acted on, the
  // action and the step's outcome (MV-PT keeps the agent's data for its model).
  void set_step_observer(StepObserver f) override { observer_ = std::move(f); }

  // DD-PPO (Wijmans et al. 2020): this agent is one rank of `group`. Its
  // envs are its shard of the run's envs (seeded as envs rank * N ... of a
  // one-process run), every minibatch is its shard of the run's minibatch
  // (minibatch_size / world rows), and the ranks average gradients, merge
  // normaliser and advantage statistics and agree on the KL early stop,
  // so every rank holds the same parameters. interactions() counts every
  // rank's. The constructor joins data_parallel_group() when one is set;
  // tests join explicitly. Starts from rank 0's parameters.
  void set_data_parallel(std::shared_ptr<DataParallelGroup> group, uint64_t seed);

  Policy& policy() override { return policy_; }
  // "fused" or "autograd": how update() computes its gradients.
  const char* update_path() const { return fused_ ? "fused" : "autograd"; }
  int64_t interactions_per_iteration() const { return config_.horizon * env_->num_envs() * world_; }
  int64_t updates() const { return updates_; }

  double rollout_seconds() const { return rollout_seconds_; }
  double update_seconds() const { return update_seconds_; }
  AgentTiming timing() const override { return {rollout_seconds_, update_seconds_, updates_}; }

  void save(CheckpointWriter& ckpt, const std::string& prefix) override;
  void load(CheckpointReader& ckpt, const std::string& prefix) override;

 private:
  friend class PpoPolicy;
  friend struct PpoAgentTestAccess;  // tests/test_ppo_fused.cpp: one update() on a given rollout
  struct Rollout {
    torch::Tensor obs, actions, log_probs, values, rewards, terminated, ended, next_values, starts;
    std::vector<torch::Tensor> states;  // recurrent: actor_h, actor_c, critic_h, critic_c, each [T, N, H]
    torch::Tensor advantages, returns;
  };

  torch::Tensor observe(const VecObs& obs, bool update_normalizer);
  Rollout collect(ScalarWriter& log, int64_t step_base);
  PpoStats update(const Rollout& r);
  // Losses of one minibatch, given the new distribution and values of its rows.
  torch::Tensor minibatch_loss(const ActionDist& dist, const torch::Tensor& values, const Rollout& r,
                               const torch::Tensor& rows, std::map<std::string, double>& acc,
                               const AdvantageNorm* norm);
  // Data-parallel: each minibatch's advantage normalisation over all ranks'
  // shards, one all-reduce for the epoch (empty without a group).
  std::vector<AdvantageNorm> merged_advantage_norms(const torch::Tensor& flat_advantages,
                                                    const std::vector<torch::Tensor>& minibatch_rows);
  // The normaliser's update with a batch (data-parallel: also kept in
  // rollout_moments_ for merge_rollout_normalizer at the rollout's end).
  void update_normalizer(const torch::Tensor& x);
  void merge_rollout_normalizer(const std::vector<torch::Tensor>& at_start);

  PpoConfig config_;
  ObservationAdapter adapter_;
  std::unique_ptr<VecEnv> env_;
  std::string tag_;
  ActorCritic model_{nullptr};
  ObsNormalizer normalizer_{nullptr};
  std::unique_ptr<FlatAdam> optimizer_;
  std::unique_ptr<FusedPpo> fused_;  // set when the model and device allow it
  PpoPolicy policy_;
  // The rollout's action sampling and the epochs' shuffles (test episodes
  // sample from torch's default generator; core/torch_generator.h).
  at::Generator generator_;
  std::shared_ptr<DataParallelGroup> group_;
  int64_t world_ = 1;
  torch::Tensor rollout_moments_;  // data-parallel: [n, sum, sum of squares] of this rank's rollout so far
  int64_t total_interactions_ = 0;
  int64_t total_updates_ = 1;
  int64_t updates_ = 0;
  double rollout_seconds_ = 0, update_seconds_ = 0;
  // Where the next rollout starts.
  VecObs obs_;
  torch::Tensor starts_;  // bool [N]: obs_ begins an episode
  RecurrentState state_;
  StepObserver observer_;
  // The order of an epoch's rows (or sequences): torch::randperm(n) from generator_, unless
  // a test sets it (tests/test_distributed.cpp gives ranks and a one-process
  // agent the same minibatch partition).
  std::function<torch::Tensor(int64_t n)> shuffle_;
};

// PPO agents for the methods composed over Agent (model_free_trainers.cpp).
AgentRecipe ppo_agent_recipe(const PpoConfig& config);

}  // namespace mvrl
