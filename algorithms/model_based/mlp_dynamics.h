// The MLP dynamics baseline of table 1: one hidden layer (128 ReLU units in
// the paper) from standardised (state, action) to the standardised state
// difference, trained by minibatch Adam on the squared error.
#pragma once

#include "algorithms/model_based/learned_dynamics.h"
#include "models/mlp.h"

namespace mvrl {

struct MlpDynamicsOptions {
  std::vector<int64_t> hidden{128};
  Activation activation = Activation::kRelu;
  double lr = 1e-3;
  int64_t epochs = 50;        // passes over all data per fit (warm-started)
  int64_t minibatch_size = 64;
};

// Reads "hidden", "activation", "lr", "epochs", "minibatch_size" (not finishing).
MlpDynamicsOptions read_mlp_dynamics_options(ConfigReader& c);

class MlpDynamics : public LearnedDynamics {
 public:
  MlpDynamics(int64_t state_dim, int64_t action_dim, MlpDynamicsOptions options);
  json fit(const Transitions& data) override;
  torch::Tensor predict(const torch::Tensor& states, const torch::Tensor& actions) override;

 private:
  torch::Tensor inputs(const torch::Tensor& states, const torch::Tensor& actions) const;

  MlpDynamicsOptions options_;
  Mlp net_;
  std::unique_ptr<torch::optim::Adam> adam_;
  torch::Tensor in_mean_, in_std_, out_mean_, out_std_;
};

}  // namespace mvrl
