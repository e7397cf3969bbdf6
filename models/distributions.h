// The two action distributions of the policies, batched over the leading
// dimension: categorical over logits, and diagonal Gaussian with per-element
// mean and log-std. log_prob and entropy sum over action dimensions.
#pragma once

#include <torch/torch.h>

namespace mvrl {

struct Categorical {
  torch::Tensor logits;  // [B, n], normalised to log-probabilities

  explicit Categorical(torch::Tensor unnormalised_logits);
  // `generator`: whose numbers (default: torch's default generator).
  torch::Tensor sample(c10::optional<at::Generator> generator = c10::nullopt) const;  // int64 [B]
  torch::Tensor mode() const;                // int64 [B]
  torch::Tensor log_prob(const torch::Tensor& actions) const;  // [B]
  torch::Tensor entropy() const;             // [B]
};

struct DiagGaussian {
  torch::Tensor mean, log_std;  // [B, d] (log_std broadcastable)

  DiagGaussian(torch::Tensor mean, torch::Tensor log_std);
  torch::Tensor sample(c10::optional<at::Generator> generator = c10::nullopt) const;  // [B, d]
  torch::Tensor rsample() const;     // reparameterised, [B, d]
  torch::Tensor mode() const { return mean; }
  torch::Tensor log_prob(const torch::Tensor& x) const;  // [B]
  torch::Tensor entropy() const;                         // [B]
  // KL(this || other), summed over d: [B].
  torch::Tensor kl(const DiagGaussian& other) const;
};

}  // namespace mvrl
