#include "envs/task_model.h"

#include <algorithm>
#include <stdexcept>

#include "envs/cartpole.h"
#include "envs/pendulum.h"
#include "envs/registry.h"

namespace mvrl {

namespace {

void check_obs(const torch::Tensor& obs, int64_t dim, const char* env) {
  if (obs.dim() != 2 || obs.size(1) != dim)
    throw std::invalid_argument(std::string(env) + " task model: expected observations [P, " + std::to_string(dim) +
                                "], got " + std::to_string(obs.dim()) + "-d");
}

torch::Tensor cartpole_outside(const torch::Tensor& obs) {
  check_obs(obs, 4, "cartpole");
  return (obs.select(1, 0).abs() > Cartpole::kXThreshold) | (obs.select(1, 2).abs() > Cartpole::kThetaThreshold);
}

}  // namespace

TaskModel cartpole_task_model() {
  TaskModel t;
  t.reward = [](const torch::Tensor& obs, const torch::Tensor&) {
    return (~cartpole_outside(obs)).to(torch::kFloat32);
  };
  t.terminated = cartpole_outside;
  return t;
}

TaskModel cartpole_shaped_task_model() {
  TaskModel t;
  t.reward = [](const torch::Tensor& obs, const torch::Tensor&) {
    const torch::Tensor inside = (~cartpole_outside(obs)).to(torch::kFloat32);
    const torch::Tensor theta = obs.select(1, 2) / Cartpole::kThetaThreshold, x = obs.select(1, 0) / Cartpole::kXThreshold;
    return inside * (1.0 - 0.5 * theta * theta - 0.25 * x * x);
  };
  t.terminated = cartpole_outside;
  return t;
}

TaskModel pendulum_task_model() {
  TaskModel t;
  t.reward = [](const torch::Tensor& obs, const torch::Tensor& action) {
    check_obs(obs, 3, "pendulum");
    const torch::Tensor th = torch::atan2(obs.select(1, 1), obs.select(1, 0));
    const torch::Tensor th_dot = obs.select(1, 2);
    const torch::Tensor u = action.reshape({obs.size(0), -1}).select(1, 0).to(torch::kFloat32).clamp(
        -Pendulum::kMaxTorque, Pendulum::kMaxTorque);
    return -(th * th + 0.1 * th_dot * th_dot + 0.001 * u * u);
  };
  return t;
}

TaskModel make_task_model(const std::string& env_name, TaskReward reward) {
  const TaskModelFactory factory = env_task_model(env_name);  // throws for an unknown env
  if (!factory) {
    std::string known;
    for (const auto& n : env_names())
      if (env_task_model(n)) known += (known.empty() ? "" : ", ") + n;
    throw std::invalid_argument("no task model for env \"" + env_name + "\" (planning needs one; available: " + known +
                                ")");
  }
  return factory(reward);
}

}  // namespace mvrl
