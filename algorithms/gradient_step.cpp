#include "algorithms/gradient_step.h"

#include <cmath>
#include <stdexcept>

namespace mvrl {

namespace {
void check_finite(double value) {
  if (!std::isfinite(value))
    throw NonFiniteLoss("non-finite loss (" + std::to_string(value) + "): stopping; the last good checkpoint is kept");
}
double check_finite_norm(double norm) {
  if (!std::isfinite(norm))
    throw NonFiniteLoss("non-finite gradient norm (" + std::to_string(norm) +
                        "): stopping before the step; the last good checkpoint is kept");
  return norm;
}
void check_finite(const torch::Tensor& loss) { check_finite(loss.item<double>()); }

// LibTorch 1.13's zero_grad() keeps zero-filled gradients, and Adam steps
// every parameter whose gradient is defined: a parameter the loss does not
// reach (the decoders during the multi-view model's latent-space prediction
// updates) would still move on its old momentum, and a run resumed from a
// checkpoint (where no gradient is defined yet) would not. Undefined
// gradients make Adam skip such parameters in both cases.
void clear_gradients(torch::optim::Optimizer& optimizer) {
  for (auto& group : optimizer.param_groups())
    for (auto& p : group.params())
      if (p.grad().defined()) p.mutable_grad().reset();
}
}  // namespace

double gradient_step(FlatAdam& optimizer, const torch::Tensor& loss, GradientClip clip) {
  check_finite(loss);
  optimizer.zero_grad();
  loss.backward();
  if (clip.max_value > 0) optimizer.clip_grad_value(clip.max_value);
  const double norm = check_finite_norm(optimizer.clip_grad_norm(clip.max_norm));
  optimizer.step();
  return norm;
}

double gradient_step(FlatAdam& optimizer, double loss, GradientClip clip) {
  check_finite(loss);
  if (clip.max_value > 0) optimizer.clip_grad_value(clip.max_value);
  const double norm = check_finite_norm(optimizer.clip_grad_norm(clip.max_norm));
  optimizer.step();
  return norm;
}

namespace {
double clip_gradients(const std::vector<torch::Tensor>& parameters, GradientClip clip) {
  if (clip.max_value > 0) torch::nn::utils::clip_grad_value_(parameters, clip.max_value);
  if (clip.max_norm > 0) return torch::nn::utils::clip_grad_norm_(parameters, clip.max_norm);
  double sq = 0;
  for (const auto& p : parameters)
    if (p.grad().defined()) sq += p.grad().pow(2).sum().item<double>();
  return std::sqrt(sq);
}
}  // namespace

double gradient_step(torch::optim::Optimizer& optimizer, const torch::Tensor& loss,
                     const std::vector<torch::Tensor>& parameters, GradientClip clip) {
  check_finite(loss);
  clear_gradients(optimizer);
  loss.backward();
  const double norm = check_finite_norm(clip_gradients(parameters, clip));
  optimizer.step();
  return norm;
}

std::vector<double> gradient_step(const std::vector<OptimizerPart>& parts, const torch::Tensor& loss) {
  check_finite(loss);
  for (const auto& part : parts) clear_gradients(*part.optimizer);
  loss.backward();
  std::vector<double> norms;
  for (const auto& part : parts) norms.push_back(check_finite_norm(clip_gradients(part.parameters, part.clip)));
  for (const auto& part : parts) part.optimizer->step();
  return norms;
}

}  // namespace mvrl
