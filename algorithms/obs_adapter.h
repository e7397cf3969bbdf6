// What an agent sees of a multi-view observation: one view (the per-view
// PPO baseline), or every view concatenated (MV-MF). In concatenated form a
// view that was not observed this step (another view was scheduled, or its
// sensor failed) is zeros, and with `indicator` the present mask [V] is
// appended, so the agent knows which slots are real. A Custom adapter maps
// the observation through any function (MV-PT: the inferred latent state).
#pragma once

#include <functional>
#include <vector>

#include <torch/torch.h>

#include "envs/vec_env.h"

namespace mvrl {

struct ObservationAdapter {
  enum class Kind { SingleView, Concat, Custom };
  Kind kind = Kind::SingleView;
  int view = 0;
  std::vector<int64_t> view_dims;  // flat size of every view
  bool indicator = false;
  std::function<torch::Tensor(const VecObs&)> custom;  // Custom: float [N, custom_dim]
  int64_t custom_dim = 0;

  static ObservationAdapter single(const std::vector<Space>& spaces, int view);
  static ObservationAdapter concat(const std::vector<Space>& spaces, bool indicator);
  static ObservationAdapter function(std::function<torch::Tensor(const VecObs&)> f, int64_t dim);

  int64_t dim() const;
  torch::Tensor encode(const VecObs& obs) const;  // float [N, dim()]
};

}  // namespace mvrl
