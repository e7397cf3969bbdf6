// The learned multi-view model seen by a planner (MV-MB, paper algorithm 1):
// state = [s, h, c] (the latent state and the memory's LSTM state), a step is
// one memory step feeding the predicted mean of s_{t+1} back in, and the
// observation a task reads is s decoded by the task view's decoder (the
// env's own observation space, e.g. the "identity" view), unscaled.
#pragma once

#include "algorithms/mv_pt/latent_model.h"
#include "algorithms/planning/planner.h"

namespace mvrl {

class LatentDynamics : public DynamicsModel {
 public:
  LatentDynamics(LatentModel& model, int64_t task_view) : model_(model), task_view_(task_view) {}
  torch::Tensor step(const torch::Tensor& state, const torch::Tensor& action) override;
  torch::Tensor observation(const torch::Tensor& state) override;

  // [N, K] latents and their memory state -> [N, K + 2H] planner states.
  torch::Tensor pack(const torch::Tensor& z, const MemoryState& memory) const;

 private:
  LatentModel& model_;
  int64_t task_view_;
};

}  // namespace mvrl
