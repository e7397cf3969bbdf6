// The interface every per-view model of the multi-view model offers, so the
// multi-view model and its losses treat conv (image) and MLP (vector) views
// alike: q(s | o) as a diagonal Gaussian, and a decoder p(o | s).
#pragma once

#include <torch/torch.h>

#include "models/distributions.h"

namespace mvrl {

// What decode() returns and how an observation is scored against it.
enum class ObservationLikelihood {
  kBernoulli,  // decode() gives per-pixel logits; the observation mean is sigmoid(logits)
  kGaussian,   // decode() gives the mean of a unit-variance Gaussian
};

class ViewModel {
 public:
  virtual ~ViewModel() = default;
  // obs [B, ...observation shape] -> q(s | o) over [B, K]; log_std = logvar / 2.
  virtual DiagGaussian encode(const torch::Tensor& obs) = 0;
  // z [B, K] -> logits or mean, [B, ...observation shape].
  virtual torch::Tensor decode(const torch::Tensor& z) = 0;
  virtual ObservationLikelihood likelihood() const = 0;
  virtual int64_t latent_dim() const = 0;
  // Shape of one observation (without the batch dimension).
  virtual std::vector<int64_t> observation_shape() const = 0;

  // The expected observation given z: sigmoid of the logits, or the mean.
  torch::Tensor reconstruct(const torch::Tensor& z) {
    const auto out = decode(z);
    return likelihood() == ObservationLikelihood::kBernoulli ? torch::sigmoid(out) : out;
  }
};

// z = mu + exp(logvar / 2) * eps, differentiable in mu and logvar.
inline torch::Tensor reparameterise(const DiagGaussian& q) { return q.rsample(); }

}  // namespace mvrl
