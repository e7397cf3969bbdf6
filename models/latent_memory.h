// The shared memory model of the multi-view model: an LSTM over
// concat(s_t, a_t) (one-hot for discrete actions) whose hidden state h_{t+1}
// gives p(s_{t+1} | h_{t+1}) through a Gaussian head with state-dependent
// std (with `residual`, the head gives s_{t+1} - s_t). Batch-first, like the Pong sequence loader: [B, T, ...].
#pragma once

#include <torch/torch.h>

#include "models/heads.h"

namespace mvrl {

struct LatentMemoryOptions {
  LatentMemoryOptions(int64_t latent_dim, int64_t action_dim, bool discrete)
      : latent_dim_(latent_dim), action_dim_(action_dim), discrete_(discrete) {}
  TORCH_ARG(int64_t, latent_dim);  // K
  TORCH_ARG(int64_t, action_dim);  // number of actions (discrete) or dimensions (continuous)
  TORCH_ARG(bool, discrete);
  TORCH_ARG(int64_t, hidden) = 32;
  // The predicted mean as s_t plus a learned change (as MPC dynamics models
  // predict state differences, Nagabandi et al. 2018): the identity part of
  // the dynamics costs nothing to learn from a few hundred transitions.
  // Off: the head gives the mean itself.
  TORCH_ARG(bool, residual) = false;
  // Where gradients are recorded on the CPU, the LSTM runs as fused_lstm
  // (models/fused_lstm.h: the same maths, forward and backward 1.3x (one
  // step) to 1.8x (8 steps) faster at the model's sizes, equal to float rounding); inference
  // (the planners, the policies' latent tracking, the exported scripts'
  // reference) stays on torch's LSTM either way.
  TORCH_ARG(bool, fused_training) = true;
};

// LSTM state, each [B, hidden]; undefined tensors mean "zeros".
struct MemoryState {
  torch::Tensor h, c;
  bool defined() const { return h.defined(); }
  MemoryState detach() const { return {h.detach(), c.detach()}; }
};

class LatentMemoryImpl : public torch::nn::Cloneable<LatentMemoryImpl> {
 public:
  explicit LatentMemoryImpl(LatentMemoryOptions options);
  void reset() override;

  MemoryState initial_state(int64_t batch, torch::Device device = torch::kCPU) const;
  // One step: z [B, K], actions int64 [B] or float [B, A] -> p(s_{t+1} | h_{t+1})
  // over [B, K]; `state` is advanced in place.
  DiagGaussian step(const torch::Tensor& z, const torch::Tensor& actions, MemoryState& state);
  // A whole sequence: z [B, T, K], actions int64 [B, T] or float [B, T, A] ->
  // the predictions for s_1..s_T over [B, T, K]; `state` (zeros if undefined)
  // is advanced in place to the state after the last step.
  DiagGaussian forward_sequence(const torch::Tensor& z, const torch::Tensor& actions, MemoryState& state);

  LatentMemoryOptions options;
  torch::nn::LSTM lstm{nullptr};
  GaussianHead head{nullptr};

 private:
  // [B, T, K] and [B, T] / [B, T, A] -> [B, T, K + A], checking shapes.
  torch::Tensor lstm_input(const torch::Tensor& z, const torch::Tensor& actions) const;
};
TORCH_MODULE(LatentMemory);

}  // namespace mvrl
