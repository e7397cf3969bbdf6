// Exact Gaussian-process regression with a squared-exponential ARD kernel,
//   k(x, x') = sf^2 exp(-1/2 sum_i (x_i - x'_i)^2 / l_i^2),
// one independent GP per output dimension (PILCO's dynamics model), batched
// over outputs so D GPs cost one batched Cholesky. Hyperparameters are kept
// as logs (always positive, well-scaled gradients); the negative log marginal
// likelihood is differentiable by autograd, so any optimiser can fit them
// (algorithms/model_based/ does it through gradient_step).
//
// Inputs and targets are standardised internally (per dimension), so the
// initial hyperparameters make sense whatever the data's units. Everything is
// computed in double: K's condition number grows fast with N.
//
// Subset of data: with more than max_points training points, a uniform random
// subset (torch's generator, so the run seed fixes it) of max_points is kept
// for both fitting and prediction; exact inference costs O(N^3).
#pragma once

#include <cstdint>

#include <torch/torch.h>

namespace mvrl {

struct GpOptions {
  GpOptions(int64_t in, int64_t out) : in_(in), out_(out) {}
  TORCH_ARG(int64_t, in);
  TORCH_ARG(int64_t, out);
  // Initial values, in standardised units.
  TORCH_ARG(double, lengthscale) = 1.0;
  TORCH_ARG(double, signal_std) = 1.0;
  TORCH_ARG(double, noise_std) = 0.1;
  // Floor of the noise std (standardised units): keeps K well conditioned
  // when the data are noise-free.
  TORCH_ARG(double, min_noise_std) = 1e-3;
  // Added to K's diagonal; raised tenfold (up to 5 times) if Cholesky fails.
  TORCH_ARG(double, jitter) = 1e-8;
  // 0: always exact on all data; else subset of data beyond this many points.
  TORCH_ARG(int64_t, max_points) = 0;
};

struct GpPrediction {
  torch::Tensor mean;      // [M, D]
  torch::Tensor variance;  // [M, D] (undefined when not asked for)
};

class GpImpl : public torch::nn::Cloneable<GpImpl> {
 public:
  explicit GpImpl(GpOptions options);
  void reset() override;

  // x [N, in], y [N, out]. Keeps a subset beyond max_points and recomputes the
  // standardisation; the hyperparameters are kept (warm start).
  void set_data(const torch::Tensor& x, const torch::Tensor& y);
  int64_t num_points() const { return x_.defined() ? x_.size(0) : 0; }

  // Summed over outputs, divided by the number of points (so a learning rate
  // suits any N); in standardised units. Differentiable in the log parameters.
  torch::Tensor negative_log_marginal_likelihood();
  // Factorises K for predict(); call after the hyperparameters changed.
  void update_posterior();
  // x [M, in] -> mean and, if asked, the variance of the latent f
  // (include_noise: of a new observation y = f + noise), in x's dtype. Float
  // inputs without variance take a float path (planning); all else is double.
  GpPrediction predict(const torch::Tensor& x, bool with_variance = false, bool include_noise = false);

  // The kernel matrix between standardised inputs, [D, N, M].
  torch::Tensor kernel(const torch::Tensor& a, const torch::Tensor& b) const;

  // In original (unstandardised) units, for reports: [D, in], [D], [D].
  torch::Tensor lengthscales() const;
  torch::Tensor signal_stds() const;
  torch::Tensor noise_stds() const;

  GpOptions options;
  torch::Tensor log_lengthscale;  // [D, in]
  torch::Tensor log_signal_std;   // [D]
  torch::Tensor log_noise_std;    // [D]

 private:
  torch::Tensor noise_variance() const;  // [D], floored
  // K + (noise + jitter) I and its Cholesky factor, raising the jitter on failure.
  torch::Tensor cholesky_of_gram();

  torch::Tensor x_, y_;  // standardised training data, [N, in] and [D, N, 1]
  torch::Tensor x_mean_, x_std_, y_mean_, y_std_;
  torch::Tensor chol_, alpha_;  // posterior: L [D, N, N], K^-1 y [D, N, 1]
  torch::Tensor x_f_, alpha_f_, log_l_f_, log_sf_f_;  // float copies for fast means
  bool posterior_valid_ = false;
};
TORCH_MODULE(Gp);

}  // namespace mvrl
