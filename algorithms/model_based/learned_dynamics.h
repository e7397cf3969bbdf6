// Dynamics models learned from transitions (s, a, s'), for the pure
// model-based comparison of table 1: PILCO's GP, the GP on concatenated views
// and the MLP. Each predicts the state difference s' - s and is refit from
// scratch data (warm-started) after every training rollout.
#pragma once

#include <torch/torch.h>

#include "core/config.h"

namespace mvrl {

// Rows are transitions; actions are float [N, A] (a Discrete action is its
// index as one float).
struct Transitions {
  torch::Tensor states, actions, next_states;

  int64_t size() const { return states.defined() ? states.size(0) : 0; }
  void append(const torch::Tensor& s, const torch::Tensor& a, const torch::Tensor& s_next);
};

class LearnedDynamics {
 public:
  virtual ~LearnedDynamics() = default;
  // Refits on all of `data`; returns what the fit reports (loss, hyperparameters).
  virtual json fit(const Transitions& data) = 0;
  // [P, S] x [P, A] -> predicted next states [P, S] (the mean).
  virtual torch::Tensor predict(const torch::Tensor& states, const torch::Tensor& actions) = 0;
};

}  // namespace mvrl
