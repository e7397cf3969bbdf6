#include "models/normalizer.h"

namespace mvrl {

ObsNormalizerImpl::ObsNormalizerImpl(ObsNormalizerOptions o) : options(o) { reset(); }

void ObsNormalizerImpl::reset() {
  mean = register_buffer("mean", torch::zeros({options.dim()}, torch::kFloat64));
  var = register_buffer("var", torch::ones({options.dim()}, torch::kFloat64));
  // SB3 starts the count at epsilon so the first batch dominates.
  count = register_buffer("count", torch::full({1}, 1e-4, torch::kFloat64));
}

void ObsNormalizerImpl::update(const torch::Tensor& batch) {
  torch::NoGradGuard no_grad;
  const auto x = batch.to(torch::kFloat64).reshape({-1, options.dim()});
  update_moments(static_cast<double>(x.size(0)), x.mean(0), x.var(0, /*unbiased=*/false));
}

void ObsNormalizerImpl::update_moments(double n, const torch::Tensor& b_mean, const torch::Tensor& b_var) {
  torch::NoGradGuard no_grad;
  const auto delta = b_mean - mean;
  const auto total = count + n;
  const auto new_mean = mean + delta * n / total;
  const auto m2 = var * count + b_var * n + delta * delta * count * n / total;
  mean.copy_(new_mean);
  var.copy_(m2 / total);
  count.copy_(total);
}

torch::Tensor ObsNormalizerImpl::normalize(const torch::Tensor& x) const {
  const auto m = mean.to(x.dtype()), s = torch::sqrt(var + options.epsilon()).to(x.dtype());
  return ((x - m) / s).clamp(-options.clip(), options.clip());
}

}  // namespace mvrl
