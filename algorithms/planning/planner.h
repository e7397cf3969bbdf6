// Planning in a model (paper algorithm 1, MV-MB; also the GP/MLP baselines of
// table 1, which must use the same planner). A planner sees any dynamics model
// only through DynamicsModel, and the task only through TaskModel
// (envs/task_model.h), so the multi-view model, a GP, an MLP or the true
// simulator are interchangeable.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include <torch/torch.h>

#include "core/config.h"
#include "envs/space.h"
#include "envs/task_model.h"

namespace mvrl {

// A batch of P model states advanced by actions. A "state" is whatever the
// model needs to go on predicting (latent s and LSTM memory for the
// multi-view model; the observation for GP/MLP dynamics), flattened to [P, S].
class DynamicsModel {
 public:
  virtual ~DynamicsModel() = default;
  // [P, S] x [P, A] (continuous) or [P] int64 (discrete) -> [P, S].
  virtual torch::Tensor step(const torch::Tensor& state, const torch::Tensor& action) = 0;
  // What the task's reward reads: the predicted observation, [P, S] -> [P, O].
  virtual torch::Tensor observation(const torch::Tensor& state) = 0;
};

struct Plan {
  torch::Tensor actions;    // [H, A] or [H] (discrete), the best sequence found
  double predicted_return;  // its return under the model
};

class Planner {
 public:
  virtual ~Planner() = default;
  // From one model state [S] (a batch of one), the best action sequence.
  // MPC executes actions[0] and replans next step.
  virtual Plan plan(DynamicsModel& model, const torch::Tensor& state, const TaskModel& task) = 0;
  // Forget what was learned from earlier plans (the warm start of CEM and
  // hill climbing); call where an episode starts.
  virtual void reset() {}
};

// "random_shooting" | "cem" | "hill_climbing"; reads its own config section
// (horizon, population, iterations, ...) strictly.
std::unique_ptr<Planner> make_planner(ConfigReader& section, const Space& action_space);

// The (discounted) return of P candidate sequences from one state [S] or
// [1, S]: actions [P, H] (discrete, int64) or [P, H, A]. Rewards are read on
// the observation each action leads to; after a predicted termination a
// sequence earns nothing more. Every planner scores candidates with this.
torch::Tensor rollout_returns(DynamicsModel& model, const torch::Tensor& state, const torch::Tensor& actions,
                              const TaskModel& task, double gamma = 1.0);

}  // namespace mvrl
