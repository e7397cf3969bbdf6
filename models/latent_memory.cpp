#include "models/latent_memory.h"

#include "models/fused_lstm.h"

namespace mvrl {

LatentMemoryImpl::LatentMemoryImpl(LatentMemoryOptions o) : options(o) { reset(); }

void LatentMemoryImpl::reset() {
  TORCH_CHECK(options.latent_dim() > 0 && options.action_dim() > 0 && options.hidden() > 0,
              "LatentMemory: latent_dim, action_dim and hidden must be positive");
  lstm = register_module(
      "lstm", torch::nn::LSTM(torch::nn::LSTMOptions(options.latent_dim() + options.action_dim(), options.hidden())
                                  .batch_first(true)));
  // Unit gain: the predicted means must be able to cover the latent range early.
  head = register_module("head", GaussianHead(GaussianHeadOptions(options.hidden(), options.latent_dim())
                                                  .state_dependent_std(true)
                                                  .gain(1.0)));
}

MemoryState LatentMemoryImpl::initial_state(int64_t batch, torch::Device device) const {
  const auto zeros = torch::zeros({batch, options.hidden()}, torch::TensorOptions().device(device));
  return {zeros, zeros.clone()};
}

torch::Tensor LatentMemoryImpl::lstm_input(const torch::Tensor& z, const torch::Tensor& actions) const {
  TORCH_CHECK(z.dim() == 3 && z.size(2) == options.latent_dim(), "LatentMemory: expected latents [B, T, ",
              options.latent_dim(), "], got ", z.sizes());
  torch::Tensor a;
  if (options.discrete()) {
    TORCH_CHECK(actions.dim() == 2 && actions.size(0) == z.size(0) && actions.size(1) == z.size(1),
                "LatentMemory: expected discrete actions [B, T] = [", z.size(0), ", ", z.size(1), "], got ",
                actions.sizes());
    a = torch::one_hot(actions.to(torch::kInt64), options.action_dim()).to(z.dtype());
  } else {
    TORCH_CHECK(actions.dim() == 3 && actions.size(0) == z.size(0) && actions.size(1) == z.size(1) &&
                    actions.size(2) == options.action_dim(),
                "LatentMemory: expected continuous actions [B, T, ", options.action_dim(), "], got ",
                actions.sizes());
    a = actions.to(z.dtype());
  }
  return torch::cat({z, a}, -1);
}

DiagGaussian LatentMemoryImpl::forward_sequence(const torch::Tensor& z, const torch::Tensor& actions,
                                                MemoryState& state) {
  const auto input = lstm_input(z, actions);
  if (!state.defined()) state = initial_state(z.size(0), z.device());
  TORCH_CHECK(state.h.dim() == 2 && state.h.size(0) == z.size(0) && state.h.size(1) == options.hidden(),
              "LatentMemory: expected state [", z.size(0), ", ", options.hidden(), "], got ", state.h.sizes());
  torch::Tensor out;
  if (options.fused_training() && torch::GradMode::is_enabled() && input.device().is_cpu() &&
      input.scalar_type() == torch::kFloat32) {
    const std::vector<torch::Tensor> w = lstm->all_weights();  // w_ih, w_hh, b_ih, b_hh
    auto [y, h, c] = fused_lstm(input, state.h, state.c, w[0], w[1], w[2], w[3]);
    out = y;
    state = {h, c};
  } else {
    // torch's LSTM wants its state as [layers, B, hidden].
    auto [y, hc] = lstm->forward(input, std::make_tuple(state.h.unsqueeze(0), state.c.unsqueeze(0)));
    out = y;
    state = {std::get<0>(hc).squeeze(0), std::get<1>(hc).squeeze(0)};
  }
  DiagGaussian p = head(out);
  if (!options.residual()) return p;
  return DiagGaussian(p.mean + z, p.log_std);
}

DiagGaussian LatentMemoryImpl::step(const torch::Tensor& z, const torch::Tensor& actions, MemoryState& state) {
  TORCH_CHECK(z.dim() == 2, "LatentMemory::step: expected latents [B, K], got ", z.sizes());
  auto p = forward_sequence(z.unsqueeze(1), actions.unsqueeze(1), state);
  return DiagGaussian(p.mean.squeeze(1), p.log_std.squeeze(1));
}

}  // namespace mvrl
