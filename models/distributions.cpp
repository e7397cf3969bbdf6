#include "models/distributions.h"

#include <cmath>

namespace mvrl {

namespace {
constexpr double kLog2Pi = 1.8378770664093453;  // log(2 pi)
}

Categorical::Categorical(torch::Tensor l) : logits(torch::log_softmax(l, -1)) {}

torch::Tensor Categorical::sample(c10::optional<at::Generator> generator) const {
  return torch::multinomial(logits.exp(), 1, /*replacement=*/true, generator).squeeze(-1);
}

torch::Tensor Categorical::mode() const { return logits.argmax(-1); }

torch::Tensor Categorical::log_prob(const torch::Tensor& a) const {
  return logits.gather(-1, a.to(torch::kInt64).unsqueeze(-1)).squeeze(-1);
}

torch::Tensor Categorical::entropy() const { return -(logits.exp() * logits).sum(-1); }

DiagGaussian::DiagGaussian(torch::Tensor m, torch::Tensor s)
    : mean(std::move(m)), log_std(s.expand_as(mean)) {}

torch::Tensor DiagGaussian::sample(c10::optional<at::Generator> generator) const {
  torch::NoGradGuard no_grad;
  if (!generator) return mean + log_std.exp() * torch::randn_like(mean);
  return mean + log_std.exp() * torch::randn(mean.sizes(), generator, mean.options());
}

torch::Tensor DiagGaussian::rsample() const { return mean + log_std.exp() * torch::randn_like(mean); }

torch::Tensor DiagGaussian::log_prob(const torch::Tensor& x) const {
  const auto z = (x - mean) * torch::exp(-log_std);
  return (-0.5 * z * z - log_std - 0.5 * kLog2Pi).sum(-1);
}

torch::Tensor DiagGaussian::entropy() const { return (log_std + 0.5 * (1.0 + kLog2Pi)).sum(-1); }

torch::Tensor DiagGaussian::kl(const DiagGaussian& o) const {
  const auto var_ratio = torch::exp(2 * (log_std - o.log_std));
  const auto t = (mean - o.mean) * torch::exp(-o.log_std);
  return (0.5 * (var_ratio + t * t - 1.0) - (log_std - o.log_std)).sum(-1);
}

}  // namespace mvrl
