// Output heads. The Gaussian head also serves the multi-view model's latent
// state p(s | ...) later; it is a plain module with a DiagGaussian out.
#pragma once

#include <torch/torch.h>

#include "models/distributions.h"

namespace mvrl {

struct CategoricalHeadOptions {
  CategoricalHeadOptions(int64_t in, int64_t n) : in_(in), n_(n) {}
  TORCH_ARG(int64_t, in);
  TORCH_ARG(int64_t, n);
  TORCH_ARG(double, gain) = 0.01;  // small: a near-uniform initial policy
};

class CategoricalHeadImpl : public torch::nn::Cloneable<CategoricalHeadImpl> {
 public:
  explicit CategoricalHeadImpl(CategoricalHeadOptions options);
  void reset() override;
  Categorical forward(const torch::Tensor& features);

  CategoricalHeadOptions options;
  torch::nn::Linear logits{nullptr};
};
TORCH_MODULE(CategoricalHead);

struct GaussianHeadOptions {
  GaussianHeadOptions(int64_t in, int64_t out) : in_(in), out_(out) {}
  TORCH_ARG(int64_t, in);
  TORCH_ARG(int64_t, out);
  // false: log-std is a free parameter per dimension (PPO's default);
  // true: a linear layer computes it from the features.
  TORCH_ARG(bool, state_dependent_std) = false;
  TORCH_ARG(double, init_log_std) = 0.0;
  TORCH_ARG(double, min_log_std) = -20.0;
  TORCH_ARG(double, max_log_std) = 2.0;
  TORCH_ARG(double, gain) = 0.01;
};

class GaussianHeadImpl : public torch::nn::Cloneable<GaussianHeadImpl> {
 public:
  explicit GaussianHeadImpl(GaussianHeadOptions options);
  void reset() override;
  DiagGaussian forward(const torch::Tensor& features);

  GaussianHeadOptions options;
  torch::nn::Linear mean{nullptr}, log_std_layer{nullptr};
  torch::Tensor log_std;  // state-independent parameter
};
TORCH_MODULE(GaussianHead);

}  // namespace mvrl
