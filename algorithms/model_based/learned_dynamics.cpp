#include "algorithms/model_based/learned_dynamics.h"

namespace mvrl {

void Transitions::append(const torch::Tensor& s, const torch::Tensor& a, const torch::Tensor& s_next) {
  if (!states.defined()) {
    states = s.clone();
    actions = a.clone();
    next_states = s_next.clone();
    return;
  }
  states = torch::cat({states, s});
  actions = torch::cat({actions, a});
  next_states = torch::cat({next_states, s_next});
}

}  // namespace mvrl
