// What every reinforcement-learning agent offers the methods built on it
// (per-view agents, MV-MF, MV-PT): PPO (ppo/ppo_agent.h) and DDPG+HER
// (ddpg_her/ddpg_her_agent.h) implement it, so a method is written once and
// composed with either.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "algorithms/obs_adapter.h"
#include "algorithms/policy.h"
#include "core/config.h"
#include "envs/space.h"

namespace mvrl {

class CheckpointReader;
class CheckpointWriter;
class ScalarWriter;

// Called after every env step an agent collects: the observation it acted
// on, the action as the env received it and the step's outcome (MV-PT
// records the agent's episodes for its model from these).
using StepObserver = std::function<void(const VecObs& obs, const torch::Tensor& env_action, const VecStep& step)>;

// What an off-policy agent's replay buffer holds when the networks read a
// representation that keeps learning (MV-PT's encoder): `stored`'s rows, and
// `encode` turns rows into the networks' input (the adapter's width) when
// acting in training and when a batch is sampled, so no stored input goes
// stale. On-policy agents, whose data lives one iteration, ignore it.
struct ReplayEncoding {
  ObservationAdapter stored;                                  // over the agent's observed spaces
  std::function<torch::Tensor(const torch::Tensor&)> encode;  // [N, stored.dim()] -> [N, adapter.dim()]
};

// Where an agent's time went.
struct AgentTiming {
  double rollout_s = 0;  // collecting (acting and stepping the envs)
  double update_s = 0;   // gradient updates
  int64_t updates = 0;   // PPO: iterations; DDPG+HER: gradient updates
  AgentTiming& operator+=(const AgentTiming& o) {
    rollout_s += o.rollout_s;
    update_s += o.update_s;
    updates += o.updates;
    return *this;
  }
  json to_json() const {
    return {{"rollout_s", rollout_s},
            {"update_s", update_s},
            {"updates", updates},
            {"seconds_per_update", updates ? update_s / static_cast<double>(updates) : 0.0}};
  }
};

class Agent {
 public:
  virtual ~Agent() = default;
  // One round of collecting and learning (PPO: a rollout and its epochs;
  // DDPG+HER: a cycle); logs train/* at `step_base` + what it used.
  // Returns the environment interactions it used.
  virtual int64_t iterate(ScalarWriter& log, int64_t step_base) = 0;
  // Environment interactions so far (the sum of iterate()'s returns).
  virtual int64_t interactions() const = 0;
  virtual Policy& policy() = 0;
  virtual AgentTiming timing() const = 0;
  // What else the agent reports for summary.json (DDPG+HER: its replay's row width).
  virtual json details() const { return json::object(); }
  // Methods that keep the agent's data (MV-PT) need it; an agent kind that
  // cannot report its steps says so when one is set.
  virtual void set_step_observer(StepObserver) {
    throw std::logic_error("this agent kind does not report its env steps (Agent::set_step_observer)");
  }
  virtual void save(CheckpointWriter& ckpt, const std::string& prefix) = 0;
  virtual void load(CheckpointReader& ckpt, const std::string& prefix) = 0;
};

// How a method builds the agents it composes: the agent kind's own config,
// read once, and what it needs of the env.
struct AgentRecipe {
  // A line for the run's log (PPO: its update path), or "".
  std::string description;
  int64_t num_envs = 1;  // training envs per agent
  // The part of the views' observations the agent reads (DDPG+HER: without
  // the goal entries, which enter the networks apart).
  // These are leading entries of each view's flat observation.
  std::function<std::vector<Space>(const std::vector<Space>& view_spaces)> observed_spaces;
  // Whether the agent learns from a replay of old data (where `replay` matters).
  bool off_policy = false;
  std::function<std::unique_ptr<Agent>(const ObservationAdapter& adapter, std::unique_ptr<VecEnv> env,
                                       int64_t total_interactions, const std::string& tag, uint64_t seed,
                                       std::optional<ReplayEncoding> replay)>
      make;
};

// The summed timing of several agents, for summary.json.
inline json agents_timing(const std::vector<const Agent*>& agents) {
  AgentTiming t;
  for (const Agent* a : agents) t += a->timing();
  return t.to_json();
}

}  // namespace mvrl
