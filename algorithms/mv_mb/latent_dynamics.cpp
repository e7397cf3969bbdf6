#include "algorithms/mv_mb/latent_dynamics.h"

#include <stdexcept>

namespace mvrl {

std::vector<std::string> imagination_names() { return {"mean", "sample_latent", "sample"}; }

Imagination imagination_from_name(const std::string& name) {
  if (name == "mean") return Imagination::mean;
  if (name == "sample_latent") return Imagination::sample_latent;
  if (name == "sample") return Imagination::sample;
  throw std::invalid_argument("unknown imagination '" + name + "' (mean, sample_latent, sample)");
}

torch::Tensor LatentDynamics::pack(const torch::Tensor& z, const MemoryState& memory) const {
  return torch::cat({z, memory.h, memory.c}, 1);
}

torch::Tensor LatentDynamics::step(const torch::Tensor& state, const torch::Tensor& action) {
  torch::NoGradGuard no_grad;
  const int64_t K = model_.latent_dim(), H = model_.model()->memory->options.hidden();
  MemoryState m{state.narrow(1, K, H).contiguous(), state.narrow(1, K + H, H).contiguous()};
  const DiagGaussian next = model_.model()->memory->step(state.narrow(1, 0, K), action, m);
  return pack(imagination_ == Imagination::mean ? next.mean : next.sample(), m);
}

torch::Tensor LatentDynamics::observation(const torch::Tensor& state) {
  torch::NoGradGuard no_grad;
  const torch::Tensor z = state.narrow(1, 0, model_.latent_dim());
  torch::Tensor x = model_.model()->reconstruct(task_view_, z);
  // The decoder is a unit-variance Gaussian in the model's scaled space.
  if (imagination_ == Imagination::sample) x = x + torch::randn_like(x);
  return model_.unscale(task_view_, x);
}

}  // namespace mvrl
