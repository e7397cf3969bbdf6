// The learned multi-view model seen by a planner (MV-MB, paper algorithm 1):
// state = [s, h, c] (the latent state and the memory's LSTM state), a step is
// one memory step, and the observation a task reads is s decoded by the task
// view's decoder (the env's own observation space, e.g. the "identity"
// view), unscaled.
//
// Imagination: the paper's algorithm 1 samples both s_{t'+1} from the
// memory's Gaussian and the observation from the decoder. Feeding back the
// means instead is deterministic but regresses to the data mean over a
// horizon, which under a 0/1 reward (Cartpole's) makes every candidate look
// equally good; sampled rollouts leave the thresholds with a probability
// that depends on the actions.
#pragma once

#include <string>
#include <vector>

#include "algorithms/mv_pt/latent_model.h"
#include "algorithms/planning/planner.h"

namespace mvrl {

enum class Imagination {
  mean,           // s_{t'+1} = predicted mean, observation = decoded mean
  sample_latent,  // s_{t'+1} ~ the memory's Gaussian, observation = decoded mean
  sample,         // both sampled (the paper's algorithm 1)
};
// Config names: "mean", "sample_latent", "sample".
const std::vector<std::pair<std::string, Imagination>>& imagination_names();

class LatentDynamics : public DynamicsModel {
 public:
  // Samples come from torch's default generator (the run seed fixes it).
  LatentDynamics(LatentModel& model, int64_t task_view, Imagination imagination = Imagination::mean)
      : model_(model), task_view_(task_view), imagination_(imagination) {}
  torch::Tensor step(const torch::Tensor& state, const torch::Tensor& action) override;
  torch::Tensor observation(const torch::Tensor& state) override;

  // [N, K] latents and their memory state -> [N, K + 2H] planner states.
  torch::Tensor pack(const torch::Tensor& z, const MemoryState& memory) const;

 private:
  LatentModel& model_;
  int64_t task_view_;
  Imagination imagination_;
};

}  // namespace mvrl
