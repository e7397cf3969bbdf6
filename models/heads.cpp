#include "models/heads.h"

#include "models/mlp.h"

namespace mvrl {

CategoricalHeadImpl::CategoricalHeadImpl(CategoricalHeadOptions o) : options(std::move(o)) { reset(); }

void CategoricalHeadImpl::reset() {
  logits = register_module("logits", torch::nn::Linear(options.in(), options.n()));
  init_linear(logits, options.gain());
}

Categorical CategoricalHeadImpl::forward(const torch::Tensor& x) { return Categorical(logits(x)); }

GaussianHeadImpl::GaussianHeadImpl(GaussianHeadOptions o) : options(std::move(o)) { reset(); }

void GaussianHeadImpl::reset() {
  mean = register_module("mean", torch::nn::Linear(options.in(), options.out()));
  init_linear(mean, options.gain());
  if (options.state_dependent_std()) {
    log_std_layer = register_module("log_std_layer", torch::nn::Linear(options.in(), options.out()));
    init_linear(log_std_layer, options.gain());
    torch::NoGradGuard g;
    log_std_layer->bias.fill_(options.init_log_std());
  } else {
    log_std = register_parameter("log_std", torch::full({options.out()}, options.init_log_std()));
  }
}

DiagGaussian GaussianHeadImpl::forward(const torch::Tensor& x) {
  torch::Tensor s = options.state_dependent_std() ? log_std_layer(x) : log_std;
  s = s.clamp(options.min_log_std(), options.max_log_std());
  return DiagGaussian(mean(x), s);
}

}  // namespace mvrl
