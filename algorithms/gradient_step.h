// The one place where an algorithm's gradients become a parameter update:
// zero, backward, (later: all-reduce across data-parallel ranks), clip, step.
// Every algorithm calls this, so scaling out changes this file only.
#pragma once

#include <stdexcept>
#include <vector>

#include <torch/torch.h>

#include "algorithms/flat_adam.h"
#include "core/errors.h"

namespace mvrl {

struct GradientClip {
  double max_norm = 0.0;   // global L2 norm clip (0: off)
  double max_value = 0.0;  // element-wise clip to [-v, v] (0: off)
};

// Returns the global gradient norm before clipping. Throws NonFiniteLoss
// when the loss or the gradient norm is not finite, before any parameter moves.
// `group`: data-parallel ranks; the gradients are averaged over them (one
// all-reduce) before clipping, and a non-finite loss on any rank stops all.
double gradient_step(torch::optim::Optimizer& optimizer, const torch::Tensor& loss,
                     const std::vector<torch::Tensor>& parameters, GradientClip clip,
                     DataParallelGroup* group = nullptr);
// The same with the flat-buffer Adam (the fast path for small networks).
double gradient_step(FlatAdam& optimizer, const torch::Tensor& loss, GradientClip clip);
// The same when the caller has already written d loss / d parameters into
// the optimiser's gradient buffer (PPO's hand-written path, ppo_fused.h).
double gradient_step(FlatAdam& optimizer, double loss, GradientClip clip);

}  // namespace mvrl

namespace mvrl {

// One loss, several optimisers with their own parameters and clipping (the
// multi-view model: the memory's Adam clips values to [-1, 1], the views'
// Adam does not): zero all, one backward, clip each set, step each.
// Returns each set's gradient norm before clipping.
struct OptimizerPart {
  torch::optim::Optimizer* optimizer = nullptr;
  std::vector<torch::Tensor> parameters;
  GradientClip clip;
};
std::vector<double> gradient_step(const std::vector<OptimizerPart>& parts, const torch::Tensor& loss,
                                  DataParallelGroup* group = nullptr);

// The same with flat-buffer Adams; `group`: each part's flat gradient is
// averaged over the ranks (one all-reduce per part) before clipping.
struct FlatAdamPart {
  FlatAdam* optimizer = nullptr;
  GradientClip clip;
};
std::vector<double> gradient_step(const std::vector<FlatAdamPart>& parts, const torch::Tensor& loss,
                                  DataParallelGroup* group = nullptr);

}  // namespace mvrl
