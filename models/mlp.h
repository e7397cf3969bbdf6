// A multilayer perceptron as a LibTorch module: Linear layers with an
// activation between them, orthogonal initialisation with per-layer gains
// (the PPO convention: sqrt(2) hidden, a chosen gain on the output layer).
#pragma once

#include <string>
#include <vector>

#include <torch/torch.h>

#include "models/activation.h"

namespace mvrl {

torch::Tensor activate(const torch::Tensor& x, Activation activation);
// Orthogonal weight with `gain`, zero bias.
void init_linear(torch::nn::Linear& layer, double gain);

struct MlpOptions {
  MlpOptions(int64_t in, std::vector<int64_t> hidden, int64_t out)
      : in_(in), hidden_(std::move(hidden)), out_(out) {}
  TORCH_ARG(int64_t, in);
  TORCH_ARG(std::vector<int64_t>, hidden);
  TORCH_ARG(int64_t, out);  // 0: no output layer (a trunk ending in its last hidden layer)
  TORCH_ARG(Activation, activation) = Activation::kTanh;
  TORCH_ARG(bool, activate_output) = false;
  TORCH_ARG(bool, orthogonal_init) = true;
  TORCH_ARG(double, output_gain) = 1.0;
};

class MlpImpl : public torch::nn::Cloneable<MlpImpl> {
 public:
  explicit MlpImpl(MlpOptions options);
  void reset() override;
  torch::Tensor forward(torch::Tensor x);
  // Width of what forward() returns.
  int64_t out_features() const;

  MlpOptions options;
  torch::nn::ModuleList layers;
};
TORCH_MODULE(Mlp);

}  // namespace mvrl
