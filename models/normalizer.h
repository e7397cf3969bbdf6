// Running mean and variance of observations (parallel-variance update, as
// Stable-Baselines3's VecNormalize), kept as module buffers so checkpoints
// save them with the model. normalize() clips to +-clip.
#pragma once

#include <torch/torch.h>

namespace mvrl {

struct ObsNormalizerOptions {
  explicit ObsNormalizerOptions(int64_t dim) : dim_(dim) {}
  TORCH_ARG(int64_t, dim);
  TORCH_ARG(double, clip) = 10.0;
  TORCH_ARG(double, epsilon) = 1e-8;
};

class ObsNormalizerImpl : public torch::nn::Cloneable<ObsNormalizerImpl> {
 public:
  explicit ObsNormalizerImpl(ObsNormalizerOptions options);
  void reset() override;
  void update(const torch::Tensor& batch);  // batch [B, dim]
  // The same from a batch's size and (float64) mean and biased variance:
  // data-parallel ranks merge their batches' moments first.
  void update_moments(double n, const torch::Tensor& batch_mean, const torch::Tensor& batch_var);
  torch::Tensor normalize(const torch::Tensor& x) const;

  ObsNormalizerOptions options;
  torch::Tensor mean, var, count;
};
TORCH_MODULE(ObsNormalizer);

}  // namespace mvrl
