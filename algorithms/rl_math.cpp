#include "algorithms/rl_math.h"

#include <cmath>
#include <limits>

namespace mvrl {

torch::Tensor gae_advantages(const torch::Tensor& rewards, const torch::Tensor& values,
                             const torch::Tensor& next_values, const torch::Tensor& terminated,
                             const torch::Tensor& ended, double gamma, double lambda) {
  TORCH_CHECK(rewards.dim() == 2, "gae_advantages: tensors must be [T, N]");
  TORCH_CHECK(values.sizes() == rewards.sizes() && next_values.sizes() == rewards.sizes() &&
                  terminated.sizes() == rewards.sizes() && ended.sizes() == rewards.sizes(),
              "gae_advantages: all tensors must have the shape of rewards");
  const auto r = rewards.to(torch::kCPU, torch::kFloat64).contiguous();
  const auto v = values.to(torch::kCPU, torch::kFloat64).contiguous();
  const auto nv = next_values.to(torch::kCPU, torch::kFloat64).contiguous();
  const auto term = terminated.to(torch::kCPU, torch::kFloat64).contiguous();
  const auto end = ended.to(torch::kCPU, torch::kFloat64).contiguous();
  const int64_t T = r.size(0), N = r.size(1);
  auto adv = torch::zeros({T, N}, torch::kFloat64);
  auto ra = r.accessor<double, 2>(), va = v.accessor<double, 2>(), na = nv.accessor<double, 2>();
  auto ta = term.accessor<double, 2>(), ea = end.accessor<double, 2>();
  auto aa = adv.accessor<double, 2>();
  for (int64_t n = 0; n < N; ++n) {
    double next_adv = 0.0;
    for (int64_t t = T - 1; t >= 0; --t) {
      const double delta = ra[t][n] + gamma * (1.0 - ta[t][n]) * na[t][n] - va[t][n];
      next_adv = delta + gamma * lambda * (1.0 - ea[t][n]) * next_adv;
      aa[t][n] = next_adv;
    }
  }
  return adv.to(rewards.options().dtype(torch::kFloat32));
}

torch::Tensor discounted_returns(const torch::Tensor& rewards, const torch::Tensor& ended,
                                 const torch::Tensor& bootstrap, double gamma) {
  const auto r = rewards.to(torch::kCPU, torch::kFloat64).contiguous();
  const auto end = ended.to(torch::kCPU, torch::kFloat64).contiguous();
  const auto b = bootstrap.to(torch::kCPU, torch::kFloat64).contiguous();
  const int64_t T = r.size(0), N = r.size(1);
  auto out = torch::zeros({T, N}, torch::kFloat64);
  auto ra = r.accessor<double, 2>(), ea = end.accessor<double, 2>();
  auto ba = b.accessor<double, 1>();
  auto oa = out.accessor<double, 2>();
  for (int64_t n = 0; n < N; ++n) {
    double g = ba[n];
    for (int64_t t = T - 1; t >= 0; --t) {
      g = ra[t][n] + gamma * (1.0 - ea[t][n]) * g;
      oa[t][n] = g;
    }
  }
  return out.to(torch::kFloat32);
}

torch::Tensor ppo_policy_loss(const torch::Tensor& log_ratio, const torch::Tensor& adv, double clip) {
  const torch::Tensor ratio = log_ratio.exp();
  return torch::max(-adv * ratio, -adv * torch::clamp(ratio, 1.0 - clip, 1.0 + clip)).mean();
}

torch::Tensor ppo_value_loss(const torch::Tensor& v, const torch::Tensor& v_old, const torch::Tensor& ret,
                             double clip) {
  if (clip <= 0) return 0.5 * (v - ret).pow(2).mean();
  const torch::Tensor v_clipped = v_old + torch::clamp(v - v_old, -clip, clip);
  return 0.5 * torch::max((v - ret).pow(2), (v_clipped - ret).pow(2)).mean();
}

void polyak_update(torch::nn::Module& target, const torch::nn::Module& source, double tau) {
  torch::NoGradGuard no_grad;
  auto tp = target.parameters(), sp = source.parameters();
  TORCH_CHECK(tp.size() == sp.size(), "polyak_update: modules differ");
  for (size_t i = 0; i < tp.size(); ++i) tp[i].mul_(tau).add_(sp[i], 1.0 - tau);
}

double explained_variance(const torch::Tensor& prediction, const torch::Tensor& target) {
  const double var_y = target.var().item<double>();
  if (var_y == 0) return std::numeric_limits<double>::quiet_NaN();
  return 1.0 - (target - prediction).var().item<double>() / var_y;
}

}  // namespace mvrl
