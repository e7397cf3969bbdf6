#include "models/mlp.h"

#include <cmath>
#include <stdexcept>

namespace mvrl {

torch::Tensor activate(const torch::Tensor& x, Activation a) {
  switch (a) {
    case Activation::kTanh: return torch::tanh(x);
    case Activation::kRelu: return torch::relu(x);
    case Activation::kElu: return torch::elu(x);
    case Activation::kIdentity: return x;
  }
  throw std::invalid_argument("activate: not an Activation");
}

void init_linear(torch::nn::Linear& layer, double gain) {
  torch::NoGradGuard no_grad;
  torch::nn::init::orthogonal_(layer->weight, gain);
  if (layer->bias.defined()) layer->bias.zero_();
}

MlpImpl::MlpImpl(MlpOptions o) : options(std::move(o)) { reset(); }

void MlpImpl::reset() {
  layers = register_module("layers", torch::nn::ModuleList());
  int64_t in = options.in();
  for (int64_t h : options.hidden()) {
    torch::nn::Linear l(in, h);
    // PPO implementations use sqrt(2) on hidden layers whatever the activation.
    if (options.orthogonal_init()) init_linear(l, std::sqrt(2.0));
    layers->push_back(l);
    in = h;
  }
  if (options.out() > 0) {
    torch::nn::Linear l(in, options.out());
    if (options.orthogonal_init()) init_linear(l, options.output_gain());
    layers->push_back(l);
  }
}

torch::Tensor MlpImpl::forward(torch::Tensor x) {
  const size_t n = layers->size();
  for (size_t i = 0; i < n; ++i) {
    x = layers->ptr<torch::nn::LinearImpl>(i)->forward(x);
    const bool is_output = options.out() > 0 && i + 1 == n;
    if (!is_output || options.activate_output()) x = activate(x, options.activation());
  }
  return x;
}

int64_t MlpImpl::out_features() const {
  if (options.out() > 0) return options.out();
  return options.hidden().empty() ? options.in() : options.hidden().back();
}

}  // namespace mvrl
