// Actor-critic for PPO: separate or shared MLP trunks, a categorical or
// diagonal-Gaussian action head and a value head. The recurrent option puts
// an LSTM cell in front of each trunk (the paper's pi(a_t | H_t) and its
// history-dependent baseline B_phi(H_t)); its state is carried by the caller
// and reset where an episode starts.
//
// Bounded Box actions: the Gaussian is unbounded; the env clips what it gets
// (as Stable-Baselines3 does) and log-probabilities are of the unclipped
// sample.
#pragma once

#include <optional>

#include <torch/torch.h>

#include "models/heads.h"
#include "models/mlp.h"

namespace mvrl {

// A categorical or a diagonal Gaussian, behind one interface.
struct ActionDist {
  std::optional<Categorical> categorical;
  std::optional<DiagGaussian> gaussian;
  torch::Tensor sample(c10::optional<at::Generator> generator = c10::nullopt) const;
  torch::Tensor mode() const;
  torch::Tensor log_prob(const torch::Tensor& actions) const;
  torch::Tensor entropy() const;
};

struct ActorCriticOptions {
  ActorCriticOptions(int64_t obs_dim, int64_t action_dim, bool discrete)
      : obs_dim_(obs_dim), action_dim_(action_dim), discrete_(discrete) {}
  TORCH_ARG(int64_t, obs_dim);
  TORCH_ARG(int64_t, action_dim);  // number of actions (discrete) or dimensions (box)
  TORCH_ARG(bool, discrete);
  TORCH_ARG(std::vector<int64_t>, hidden) = std::vector<int64_t>{64, 64};
  TORCH_ARG(Activation, activation) = Activation::kTanh;
  TORCH_ARG(bool, shared_trunk) = false;
  TORCH_ARG(bool, recurrent) = false;
  TORCH_ARG(int64_t, lstm_hidden) = 64;
  TORCH_ARG(bool, state_dependent_std) = false;
  TORCH_ARG(double, init_log_std) = 0.0;
};

// LSTM state of the actor and critic cells: each [B, H]; empty when not recurrent.
struct RecurrentState {
  torch::Tensor actor_h, actor_c, critic_h, critic_c;
  bool defined() const { return actor_h.defined(); }
  RecurrentState index(const torch::Tensor& rows) const;
  RecurrentState detach() const;
  // Zeros the rows where `starts` (bool [B]) is true.
  RecurrentState reset_where(const torch::Tensor& starts) const;
};

class ActorCriticImpl : public torch::nn::Cloneable<ActorCriticImpl> {
 public:
  explicit ActorCriticImpl(ActorCriticOptions options);
  void reset() override;

  RecurrentState initial_state(int64_t batch) const;  // zeros (or empty)
  // One step: obs [B, obs_dim]; `state` in, next state out (recurrent only).
  std::pair<ActionDist, torch::Tensor> forward(const torch::Tensor& obs, RecurrentState* state = nullptr);
  torch::Tensor value(const torch::Tensor& obs, RecurrentState* state = nullptr);
  // A sequence: obs [T, B, obs_dim], starts bool [T, B] (reset the state
  // before step t); returns the distribution over [T*B] rows and values [T*B].
  std::pair<ActionDist, torch::Tensor> forward_sequence(const torch::Tensor& obs, const torch::Tensor& starts,
                                                        RecurrentState state);

  ActorCriticOptions options;
  Mlp actor_trunk{nullptr}, critic_trunk{nullptr};
  torch::nn::LSTMCell actor_lstm{nullptr}, critic_lstm{nullptr};
  CategoricalHead categorical{nullptr};
  GaussianHead gaussian{nullptr};
  torch::nn::Linear value_head{nullptr};

 private:
  ActionDist head(const torch::Tensor& features);
};
TORCH_MODULE(ActorCritic);

}  // namespace mvrl
