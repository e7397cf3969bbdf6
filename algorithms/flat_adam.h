// Adam over one flat buffer. The module's parameters and their gradients are
// re-pointed into two contiguous tensors, so a whole update (zeroing,
// global-norm clipping, the Adam step) is a handful of tensor ops instead of
// ~10 per parameter tensor: at the sizes of RL policies per-op dispatch, not
// arithmetic, is what an update costs. The maths is torch::optim::Adam's
// (bias-corrected, no weight decay, no amsgrad).
#pragma once

#include <memory>
#include <vector>

#include <torch/torch.h>

#include "core/checkpoint.h"
#include "core/distributed.h"

namespace mvrl {

struct FlatAdamOptions {
  double lr = 3e-4;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
};

class FlatAdam {
 public:
  // Takes over `parameters` (all must be on one device, float32): their data
  // and gradients become views into this optimiser's flat buffers.
  FlatAdam(std::vector<torch::Tensor> parameters, FlatAdamOptions options);

  // Zeroes the gradient buffer, and re-points a parameter's gradient into it
  // where something else reset or replaced it (a torch optimiser's
  // zero_grad over the same parameters).
  void zero_grad();
  // Global L2 norm of the gradient; scales it down to max_norm when above (max_norm > 0).
  double clip_grad_norm(double max_norm);
  void clip_grad_value(double max_value) { grad_.clamp_(-max_value, max_value); }
  void step();

  // Data-parallel training: gradient_step() averages the flat gradient over
  // the group's ranks (one all-reduce) before clipping, and the parameters
  // start from rank 0's values (one broadcast, here).
  void set_data_parallel(std::shared_ptr<DataParallelGroup> group);
  DataParallelGroup* data_parallel() const { return group_.get(); }
  torch::Tensor& flat_gradient() { return grad_; }

  double lr() const { return options_.lr; }
  void set_lr(double lr) { options_.lr = lr; }
  int64_t steps() const { return step_; }

  // Loading a module replaces its parameters' storage; rebind() copies their
  // values back into the flat buffer and re-points them. load() does it.
  void rebind();
  void save(CheckpointWriter& ckpt, const std::string& name) const;
  // Call after the module's parameters were loaded.
  void load(CheckpointReader& ckpt, const std::string& name);
  // The moments and step count of a torch::optim::Adam over the same
  // parameters (a checkpoint written before this optimiser replaced it);
  // a parameter it never stepped starts at zero. Call after rebind().
  void load_torch_adam_state(torch::optim::Adam& adam);

 private:
  std::vector<torch::Tensor> params_;
  std::vector<int64_t> offsets_;  // params_[i] is flat_[offsets_[i] : offsets_[i] + numel]
  FlatAdamOptions options_;
  torch::Tensor flat_, grad_, exp_avg_, exp_avg_sq_;
  int64_t step_ = 0;
  std::shared_ptr<DataParallelGroup> group_;
};

}  // namespace mvrl
