// The per-view VAE for vector observations (Cartpole, Hopper, ... and the
// synthetic tests): an MLP trunk with a Gaussian head for q(s | o), and an MLP
// decoder giving the mean of a unit-variance Gaussian p(o | s).
#pragma once

#include <vector>

#include <torch/torch.h>

#include "models/heads.h"
#include "models/mlp.h"
#include "models/view_model.h"

namespace mvrl {

struct MlpVAEOptions {
  explicit MlpVAEOptions(int64_t obs_dim) : obs_dim_(obs_dim) {}
  TORCH_ARG(int64_t, obs_dim);
  TORCH_ARG(int64_t, latent_dim) = 32;  // K
  // Encoder widths; the decoder mirrors them.
  TORCH_ARG(std::vector<int64_t>, hidden) = std::vector<int64_t>{64, 64};
  TORCH_ARG(Activation, activation) = Activation::kRelu;
};

class MlpVAEImpl : public torch::nn::Cloneable<MlpVAEImpl>, public ViewModel {
 public:
  explicit MlpVAEImpl(MlpVAEOptions options);
  void reset() override;

  DiagGaussian encode(const torch::Tensor& obs) override;  // [B, obs_dim] -> [B, K]
  torch::Tensor decode(const torch::Tensor& z) override;   // [B, K] -> mean [B, obs_dim]
  ObservationLikelihood likelihood() const override { return ObservationLikelihood::kGaussian; }
  int64_t latent_dim() const override { return options.latent_dim(); }
  std::vector<int64_t> observation_shape() const override { return {options.obs_dim()}; }

  MlpVAEOptions options;
  Mlp encoder{nullptr};
  GaussianHead posterior{nullptr};
  Mlp decoder{nullptr};
};
TORCH_MODULE(MlpVAE);

}  // namespace mvrl
