#include "algorithms/gradient_step.h"

#include <cmath>
#include <limits>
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

// Data-parallel: the ranks' gradients averaged, one all-reduce of the flat
// buffer. A rank whose loss is not finite contributes NaN, so every rank
// sees a non-finite norm and all stop at the same step (the decision is
// agreed without a second collective).
void average_gradients(FlatAdam& optimizer, bool finite_loss, DataParallelGroup* group) {
  if (group == nullptr) return;
  if (!finite_loss) optimizer.flat_gradient().fill_(std::numeric_limits<float>::quiet_NaN());
  group->all_reduce_mean(optimizer.flat_gradient(), "the gradient");
}
}  // namespace

double gradient_step(FlatAdam& optimizer, const torch::Tensor& loss, GradientClip clip) {
  return gradient_step({FlatAdamPart{&optimizer, clip}}, loss, optimizer.data_parallel()).front();
}

double gradient_step(FlatAdam& optimizer, double loss, GradientClip clip) {
  if (optimizer.data_parallel() == nullptr) check_finite(loss);
  else average_gradients(optimizer, std::isfinite(loss), optimizer.data_parallel());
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

namespace {
// Data-parallel: first the ranks agree whether every loss is finite (a rank
// with a non-finite loss has no gradients, so the buffers would differ),
// then every defined gradient of `sets` is averaged in one all-reduce.
void average_gradients(const std::vector<const std::vector<torch::Tensor>*>& sets, bool finite_loss,
                       DataParallelGroup& group) {
  const double bad = group.sum(finite_loss ? 0.0 : 1.0, "whether every rank's loss is finite");
  if (bad > 0)
    throw NonFiniteLoss("non-finite loss on " + std::to_string(static_cast<int64_t>(bad)) +
                        " data-parallel rank(s): stopping; the last good checkpoint is kept");
  std::vector<torch::Tensor> grads;
  for (const auto* set : sets)
    for (const auto& p : *set)
      if (p.grad().defined()) grads.push_back(p.grad());
  if (grads.empty()) return;
  std::vector<torch::Tensor> flat;
  for (const auto& g : grads) flat.push_back(g.reshape({-1}));
  torch::Tensor buffer = torch::cat(flat);
  group.all_reduce_mean(buffer, "the gradient");
  int64_t off = 0;
  for (auto& g : grads) {
    g.copy_(buffer.narrow(0, off, g.numel()).view(g.sizes()));
    off += g.numel();
  }
}

// backward(), or with `group` the data-parallel form of it.
void backward(const torch::Tensor& loss, const std::vector<const std::vector<torch::Tensor>*>& sets,
              DataParallelGroup* group) {
  if (group == nullptr) {
    check_finite(loss);
    loss.backward();
    return;
  }
  const bool finite = std::isfinite(loss.item<double>());
  if (finite) loss.backward();
  average_gradients(sets, finite, *group);
}
}  // namespace

double gradient_step(torch::optim::Optimizer& optimizer, const torch::Tensor& loss,
                     const std::vector<torch::Tensor>& parameters, GradientClip clip, DataParallelGroup* group) {
  clear_gradients(optimizer);
  backward(loss, {&parameters}, group);
  const double norm = check_finite_norm(clip_gradients(parameters, clip));
  optimizer.step();
  return norm;
}

std::vector<double> gradient_step(const std::vector<OptimizerPart>& parts, const torch::Tensor& loss,
                                  DataParallelGroup* group) {
  for (const auto& part : parts) clear_gradients(*part.optimizer);
  std::vector<const std::vector<torch::Tensor>*> sets;
  for (const auto& part : parts) sets.push_back(&part.parameters);
  backward(loss, sets, group);
  std::vector<double> norms;
  for (const auto& part : parts) norms.push_back(check_finite_norm(clip_gradients(part.parameters, part.clip)));
  for (const auto& part : parts) part.optimizer->step();
  return norms;
}

std::vector<double> gradient_step(const std::vector<FlatAdamPart>& parts, const torch::Tensor& loss,
                                  DataParallelGroup* group) {
  for (const auto& part : parts) part.optimizer->zero_grad();
  if (group == nullptr) {
    check_finite(loss);
    loss.backward();
  } else {
    // A rank whose loss is not finite sends NaN gradients, so every rank sees a non-finite norm and stops.
    const bool finite = std::isfinite(loss.item<double>());
    if (finite) loss.backward();
    for (const auto& part : parts) average_gradients(*part.optimizer, finite, group);
  }
  std::vector<double> norms;
  for (const auto& part : parts) {
    if (part.clip.max_value > 0) part.optimizer->clip_grad_value(part.clip.max_value);
    norms.push_back(check_finite_norm(part.optimizer->clip_grad_norm(part.clip.max_norm)));
  }
  for (const auto& part : parts) part.optimizer->step();
  return norms;
}

}  // namespace mvrl
