// One DDPG + HER agent (Lillicrap et al. 2015; Andrychowicz et al. 2017, as
// OpenAI Baselines' her/ddpg.py): a deterministic actor pi(o, g) and a
// critic Q(o, g, a), their Polyak-averaged targets, running normalisers for
// observations and goals, the HER replay buffer and the VecEnv it collects
// from. cycle() is one Baselines cycle: collect, `batches` updates, one target
// update. It reads top to bottom in ddpg_her_agent.cpp.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "algorithms/agent.h"
#include "algorithms/ddpg_her/ddpg_her_config.h"
#include "algorithms/ddpg_her/her_buffer.h"
#include "algorithms/flat_adam.h"
#include "algorithms/policy.h"
#include "algorithms/obs_adapter.h"
#include "core/checkpoint.h"
#include "core/scalars.h"
#include "envs/registry.h"
#include "models/mlp.h"
#include "core/distributed.h"
#include "models/normalizer.h"

namespace mvrl {

// A goal env's multi-view observation taken apart: what the adapter makes of
// the views' observation parts, and the goals (the same in every view, as
// views do not touch them; averaged over the present views).
struct GoalObs {
  torch::Tensor obs;       // [N, adapter.dim()]
  torch::Tensor achieved;  // [N, G]
  torch::Tensor desired;   // [N, G]
};

// `adapter` is built over the observation parts (views' sizes minus 2G).
GoalObs split_goal_obs(const VecObs& obs, const ObservationAdapter& adapter, int64_t goal_dim);
// The views' spaces with the goal entries removed, for building the adapter.
std::vector<Space> observation_part_spaces(const std::vector<Space>& view_spaces, int64_t goal_dim);

// By default the replay buffer stores the adapter's output; with a
// ReplayEncoding (agent.h) it stores raw rows and encodes them when read.
class DdpgHerAgent;

class DdpgHerPolicy : public Policy {
 public:
  explicit DdpgHerPolicy(DdpgHerAgent& agent) : agent_(agent) {}
  // deterministic: the actor's action; otherwise with the training exploration.
  torch::Tensor act(const VecObs& obs, bool deterministic) override;
  void to_script(PolicyScript& script) override;  // the deterministic actor

 private:
  DdpgHerAgent& agent_;
};

class DdpgHerAgent : public Agent {
 public:
  // `goal_env` gives compute_reward for relabelling (any instance of the env).
  // `adapter` maps observations to the networks' input (test episodes use it
  // in every view); `replay`, when given, says what the buffer stores instead.
  DdpgHerAgent(const DdpgHerConfig& config, ObservationAdapter adapter, std::shared_ptr<const Env> goal_env,
               std::unique_ptr<VecEnv> env, int64_t total_interactions, std::string tag, uint64_t seed,
               std::optional<ReplayEncoding> replay = std::nullopt);

  // One cycle (Agent::iterate); logs train/* every `cycles` cycles at `step_base` + its
  // interactions. Returns the environment interactions it used.
  int64_t iterate(ScalarWriter& log, int64_t step_base) override;
  int64_t interactions() const override { return cycles_ * interactions_per_cycle(); }

  // Data-parallel, as Baselines' HER with MPI: this agent is one rank of
  // `group`, with its own envs (its own `rollouts`, seeded as envs rank * N
  // ... of a one-process run) and its own buffer; the ranks average
  // gradients and merge the normalisers' new statistics once per cycle, so
  // every rank holds the same networks. interactions() counts every rank's.
  // The constructor joins data_parallel_group() when one is set.
  void set_data_parallel(std::shared_ptr<DataParallelGroup> group, uint64_t seed);

  Policy& policy() override { return policy_; }
  int64_t interactions_per_cycle() const { return steps_per_cycle_ * env_->num_envs() * world_; }
  const HerReplayBuffer& buffer() const { return *buffer_; }
  int64_t updates() const { return updates_; }
  double rollout_seconds() const { return rollout_seconds_; }
  double update_seconds() const { return update_seconds_; }
  AgentTiming timing() const override { return {rollout_seconds_, update_seconds_, updates_}; }

  // Actions in [-1, 1] for normalised-space inputs (raw o, g in, clipped and normalised here).
  // `generator`: the exploration's numbers (default: torch's default generator,
  // as test episodes draw; training draws from the agent's own).
  torch::Tensor actions(const torch::Tensor& obs, const torch::Tensor& goal, bool explore,
                        c10::optional<at::Generator> generator = c10::nullopt);
  // Env actions (the action space's bounds) from [-1, 1].
  torch::Tensor to_env_actions(const torch::Tensor& unit) const;
  // One gradient update of critic and actor on a sampled batch; the losses.
  std::map<std::string, double> update();
  void update_targets();
  // Called with every episode the agent stores (rows as the buffer holds
  // them, actions in [-1, 1]), after it is stored.
  void set_episode_observer(std::function<void(const HerEpisode&)> f) { observer_ = std::move(f); }
  void set_step_observer(StepObserver f) override { step_observer_ = std::move(f); }
  json details() const override;

  void save(CheckpointWriter& ckpt, const std::string& prefix) override;
  void load(CheckpointReader& ckpt, const std::string& prefix) override;

 private:
  friend class DdpgHerPolicy;
  // The running episode of one env, row by row.
  struct Pending {
    std::vector<torch::Tensor> obs, obs_next, achieved, achieved_next, goal, action;
  };

  torch::Tensor input(const torch::Tensor& obs, const torch::Tensor& goal) const;  // clip, normalise, concat
  const ObservationAdapter& stored_adapter() const { return replay_ ? replay_->stored : adapter_; }
  torch::Tensor features(const torch::Tensor& rows) const { return replay_ ? replay_->encode(rows) : rows; }
  void collect_step();
  void finish_episode(int env, double success);
  // Data-parallel: the cycle's normaliser inputs of every rank, merged.
  void merge_normalizer(ObsNormalizer& norm, std::vector<torch::Tensor>& rows, const char* what);

  DdpgHerConfig config_;
  ObservationAdapter adapter_;
  std::optional<ReplayEncoding> replay_;
  std::function<void(const HerEpisode&)> observer_;
  StepObserver step_observer_;
  std::shared_ptr<const Env> env_proto_;
  const GoalEnv* goal_env_;
  std::unique_ptr<VecEnv> env_;
  std::string tag_;
  int64_t goal_dim_, action_dim_, steps_per_cycle_;
  torch::Tensor action_low_, action_high_;
  Mlp actor_{nullptr}, critic_{nullptr}, actor_target_{nullptr}, critic_target_{nullptr};
  ObsNormalizer obs_norm_{nullptr}, goal_norm_{nullptr};
  std::unique_ptr<FlatAdam> actor_opt_, critic_opt_;
  std::unique_ptr<HerReplayBuffer> buffer_;
  DdpgHerPolicy policy_;
  VecObs obs_;
  std::vector<Pending> pending_;
  int64_t cycles_ = 0, updates_ = 0;
  double rollout_seconds_ = 0, update_seconds_ = 0;
  // Sums over the current logging period (saved, so a resumed log is identical).
  std::map<std::string, double> period_;
  std::shared_ptr<DataParallelGroup> group_;
  at::Generator generator_;  // exploration and replay sampling in training (core/torch_generator.h)
  int64_t world_ = 1;
  // Data-parallel: this cycle's normaliser inputs, merged at its end (empty between cycles).
  std::vector<torch::Tensor> obs_norm_rows_, goal_norm_rows_;
};

// An instance of `env` for compute_reward; throws ConfigError naming `method`
// unless the env is goal-conditioned.
std::shared_ptr<const Env> make_goal_env(const EnvConfig& env, const std::string& method);

// DDPG+HER agents for the methods composed over Agent
// (model_free_trainers.cpp); throws ConfigError unless `env` is goal-conditioned.
AgentRecipe ddpg_her_agent_recipe(const DdpgHerConfig& config, const EnvConfig& env);

}  // namespace mvrl
