#include "algorithms/mv_mb/latent_dynamics.h"

#include <stdexcept>

namespace mvrl {

const std::vector<std::pair<std::string, Imagination>>& imagination_names() {
  static const std::vector<std::pair<std::string, Imagination>> names{
      {"mean", Imagination::mean}, {"sample_latent", Imagination::sample_latent}, {"sample", Imagination::sample}};
  return names;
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
