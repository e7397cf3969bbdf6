// The maths every RL algorithm shares, in one place with its own tests:
// generalised advantage estimation, discounted returns, Polyak averaging,
// explained variance.
#pragma once

#include <torch/torch.h>

namespace mvrl {

// GAE(lambda) over a rollout, time-major [T, N]:
//   delta_t = r_t + gamma * (1 - terminated_t) * next_value_t - value_t
//   A_t     = delta_t + gamma * lambda * (1 - ended_t) * A_{t+1}
// next_value_t is V(s_{t+1}): the next row's value inside an episode, the
// value of the final observation where the episode was truncated (a time
// limit is not a terminal state), anything where it terminated. ended_t is
// terminated or truncated: no advantage flows across an episode boundary.
torch::Tensor gae_advantages(const torch::Tensor& rewards, const torch::Tensor& values,
                             const torch::Tensor& next_values, const torch::Tensor& terminated,
                             const torch::Tensor& ended, double gamma, double lambda);

// Monte-Carlo discounted returns G_t = r_t + gamma (1 - ended_t) G_{t+1},
// cut at episode ends; `bootstrap` [N] stands for G after the last row (used
// only where the last row did not end an episode).
torch::Tensor discounted_returns(const torch::Tensor& rewards, const torch::Tensor& ended,
                                 const torch::Tensor& bootstrap, double gamma);

// PPO's clipped surrogate, to be minimised:
//   mean( max(-A * r, -A * clip(r, 1 - eps, 1 + eps)) ),  r = exp(log_ratio).
torch::Tensor ppo_policy_loss(const torch::Tensor& log_ratio, const torch::Tensor& advantages, double clip);
// 0.5 * mean((v - R)^2), or with clip > 0 the clipped form
// 0.5 * mean(max((v - R)^2, (v_old + clip(v - v_old, -c, c) - R)^2)).
torch::Tensor ppo_value_loss(const torch::Tensor& values, const torch::Tensor& old_values,
                             const torch::Tensor& returns, double clip);

// target <- tau * target + (1 - tau) * source, parameter by parameter.
// (tau is the paper's "average coefficient", 0.95 for DDPG+HER.)
void polyak_update(torch::nn::Module& target, const torch::nn::Module& source, double tau);

// 1 - Var[target - prediction] / Var[target]; NaN when Var[target] = 0.
double explained_variance(const torch::Tensor& prediction, const torch::Tensor& target);

}  // namespace mvrl
