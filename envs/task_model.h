// The task as a function of (predicted) observations, for planning in a
// model (MV-MB, and the GP/MLP baselines): every env that can be planned in
// gives its reward and termination on batches of observations in the env's
// own observation space (the "identity" view), so a planner can score
// sequences a model predicts without the simulator.
#pragma once

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <torch/torch.h>

#include "core/config.h"

namespace mvrl {

// Reward and termination as functions of (predicted) observation and action,
// batched. `obs` is the observation the action leads to (o_{t+1} for a_t),
// so a reward that depends on where the system goes (Cartpole: still inside
// the thresholds) is scored on the prediction, not on what is already known.
struct TaskModel {
  // [P, O], action ([P] int64 or [P, A] float) -> [P] reward
  std::function<torch::Tensor(const torch::Tensor& obs, const torch::Tensor& action)> reward;
  // [P, O] -> [P] bool; undefined/empty function = never terminates
  std::function<torch::Tensor(const torch::Tensor& obs)> terminated;
};

// Cartpole: 1 while the cart (|x| <= 2.4) and the pole (|theta| <= 12 deg)
// are inside the thresholds, terminated outside them.
TaskModel cartpole_task_model();
// Pendulum: -(th^2 + 0.1 th_dot^2 + 0.001 u^2), th = atan2(sin, cos) of the
// observation (cos th, sin th, th_dot), u clipped to +-2; never terminates.
// Gym scores the state a torque starts from; here the one it leads to (the
// same cost one step later, which is what a planner can influence).
TaskModel pendulum_task_model();
// Cartpole with a dense reward for planners (not the paper's): inside the
// thresholds 1 - (theta / 12 deg)^2 / 2 - (x / 2.4)^2 / 4, terminated outside.
// The task's 0/1 reward gives every sequence the full horizon's score when a
// model never predicts a fall within the horizon; this ranks them anyway.
TaskModel cartpole_shaped_task_model();
// What a planner scores: the env's own reward, or a dense surrogate where
// the env has one (else its own).
enum class TaskReward { kTask, kShaped };
inline const std::vector<std::pair<std::string, TaskReward>>& task_reward_names() {
  static const std::vector<std::pair<std::string, TaskReward>> names{{"task", TaskReward::kTask},
                                                                     {"shaped", TaskReward::kShaped}};
  return names;
}

// An env that can be planned in gives its task model in its registration
// (EnvRegistration::with_task_model, envs/registry.h; built in: cartpole,
// pendulum). Throws std::invalid_argument for envs without one, naming those
// that have one.
TaskModel make_task_model(const std::string& env_name, TaskReward reward = TaskReward::kTask);

}  // namespace mvrl
