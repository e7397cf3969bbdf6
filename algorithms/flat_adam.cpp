#include "algorithms/flat_adam.h"

#include <algorithm>
#include <cmath>

namespace mvrl {

FlatAdam::FlatAdam(std::vector<torch::Tensor> parameters, FlatAdamOptions options)
    : params_(std::move(parameters)), options_(options) {
  TORCH_CHECK(!params_.empty(), "FlatAdam: no parameters");
  int64_t total = 0;
  for (const auto& p : params_) {
    TORCH_CHECK(p.scalar_type() == torch::kFloat32, "FlatAdam: parameters must be float32");
    TORCH_CHECK(p.device() == params_[0].device(), "FlatAdam: parameters must share one device");
    total += p.numel();
  }
  const auto opts = params_[0].options().requires_grad(false);
  flat_ = torch::empty({total}, opts);
  grad_ = torch::zeros({total}, opts);
  exp_avg_ = torch::zeros({total}, opts);
  exp_avg_sq_ = torch::zeros({total}, opts);
  rebind();
}

void FlatAdam::zero_grad() {
  grad_.zero_();
  float* base = grad_.data_ptr<float>();
  for (size_t i = 0; i < params_.size(); ++i) {
    torch::Tensor& p = params_[i];
    if (!p.grad().defined() || p.grad().data_ptr<float>() != base + offsets_[i])
      p.mutable_grad() = grad_.narrow(0, offsets_[i], p.numel()).view(p.sizes());
  }
}

void FlatAdam::rebind() {
  torch::NoGradGuard no_grad;
  int64_t off = 0;
  offsets_.clear();
  for (auto& p : params_) {
    const int64_t n = p.numel();
    offsets_.push_back(off);
    flat_.narrow(0, off, n).copy_(p.detach().reshape({-1}));
    // The parameter keeps its identity (autograd, module registration); only
    // its storage moves. With a gradient already defined, backward
    // accumulates into it in place, so it stays a view of grad_.
    p.set_data(flat_.narrow(0, off, n).view(p.sizes()));
    p.mutable_grad() = grad_.narrow(0, off, n).view(p.sizes());
    off += n;
  }
}

void FlatAdam::set_data_parallel(std::shared_ptr<DataParallelGroup> group) {
  group_ = std::move(group);
  if (!group_) return;
  torch::NoGradGuard no_grad;
  group_->broadcast(flat_, 0, "initial parameters");
}

double FlatAdam::clip_grad_norm(double max_norm) {
  const double norm = grad_.norm().item<double>();
  if (max_norm > 0 && norm > max_norm) grad_.mul_(max_norm / (norm + 1e-6));
  return norm;
}

void FlatAdam::step() {
  torch::NoGradGuard no_grad;
  ++step_;
  const double bc1 = 1.0 - std::pow(options_.beta1, static_cast<double>(step_));
  const double bc2 = 1.0 - std::pow(options_.beta2, static_cast<double>(step_));
  exp_avg_.mul_(options_.beta1).add_(grad_, 1.0 - options_.beta1);
  exp_avg_sq_.mul_(options_.beta2).addcmul_(grad_, grad_, 1.0 - options_.beta2);
  const torch::Tensor denom = (exp_avg_sq_.sqrt() / std::sqrt(bc2)).add_(options_.eps);
  flat_.addcdiv_(exp_avg_, denom, -options_.lr / bc1);
}

void FlatAdam::save(CheckpointWriter& ckpt, const std::string& name) const {
  ckpt.add_tensor(name + ".exp_avg", exp_avg_);
  ckpt.add_tensor(name + ".exp_avg_sq", exp_avg_sq_);
  ckpt.add_counter(name + ".step", step_);
  ckpt.add_json(name + ".lr", options_.lr);
}

void FlatAdam::load(CheckpointReader& ckpt, const std::string& name) {
  rebind();
  const torch::Tensor m = ckpt.tensor(name + ".exp_avg"), v = ckpt.tensor(name + ".exp_avg_sq");
  if (m.numel() != exp_avg_.numel() || v.numel() != exp_avg_sq_.numel())
    throw CheckpointError("optimizer \"" + name + "\" holds " + std::to_string(m.numel()) +
                          " values, this model has " + std::to_string(exp_avg_.numel()) + " parameters");
  exp_avg_.copy_(m);
  exp_avg_sq_.copy_(v);
  step_ = ckpt.counter(name + ".step");
  options_.lr = ckpt.json_value(name + ".lr").get<double>();
}

void FlatAdam::load_torch_adam_state(torch::optim::Adam& adam) {
  torch::NoGradGuard no_grad;
  exp_avg_.zero_();
  exp_avg_sq_.zero_();
  step_ = 0;
  auto& states = adam.state();
  for (size_t i = 0; i < params_.size(); ++i) {
    const auto it = states.find(c10::guts::to_string(params_[i].unsafeGetTensorImpl()));
    if (it == states.end()) continue;
    const auto& s = static_cast<const torch::optim::AdamParamState&>(*it->second);
    const int64_t n = params_[i].numel();
    exp_avg_.narrow(0, offsets_[i], n).copy_(s.exp_avg().reshape({-1}));
    exp_avg_sq_.narrow(0, offsets_[i], n).copy_(s.exp_avg_sq().reshape({-1}));
    step_ = std::max(step_, s.step());
  }
}

}  // namespace mvrl
