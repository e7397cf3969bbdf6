// Many copies of one multi-view env stepped together, written once for every
// env: actions in, batched tensors out, automatic reset at episode end (the
// returned observation is then the new episode's first; the terminal one is
// in final_obs), and per-episode return and length.
#pragma once

#include <functional>
#include <memory>
#include <vector>

#include <torch/torch.h>

#include "envs/multi_view_env.h"
#include "envs/thread_pool.h"

namespace mvrl {

struct VecObs {
  std::vector<torch::Tensor> views;  // views[j]: float [N, *shape_j]
  torch::Tensor present;             // uint8 [N, V]
  torch::Tensor active;              // int64 [N], -1 in "all" mode
};

struct EpisodeEnd {
  int env = 0;
  double ret = 0.0;
  int64_t length = 0;
  bool truncated = false;  // reached the time limit without terminating
};

struct VecStep {
  VecObs obs;
  torch::Tensor reward;      // float [N]
  torch::Tensor terminated;  // bool [N]
  torch::Tensor truncated;   // bool [N]
  VecObs final_obs;          // rows of envs that just ended hold their last observation
  std::vector<EpisodeEnd> episodes;  // episodes that ended on this step
};

using MultiViewEnvFactory = std::function<std::unique_ptr<MultiViewEnv>()>;

class VecEnv {
 public:
  // threads <= 1 steps the envs on the calling thread.
  VecEnv(const MultiViewEnvFactory& factory, int num_envs, int threads = 1);

  // Env i is seeded with derive_seed(seed, first_index + i): the same numbers
  // as a single env reset(derive_seed(seed, first_index + i)) and stepped
  // alone. A data-parallel rank's envs continue the numbering of the ranks
  // before it, so the ranks together step the envs of a one-process run.
  VecObs reset(uint64_t seed, int64_t first_index = 0);
  // actions: int64 [N] (or [N, 1]) for a Discrete action space, float [N, A] for a Box.
  VecStep step(const torch::Tensor& actions);

  int num_envs() const { return static_cast<int>(envs_.size()); }
  int num_views() const { return envs_.front()->num_views(); }
  const std::vector<Space>& view_spaces() const { return envs_.front()->view_spaces(); }
  const std::vector<std::string>& view_names() const { return envs_.front()->view_names(); }
  const Space& action_space() const { return envs_.front()->action_space(); }
  const EnvSpec& spec() const { return envs_.front()->spec(); }
  MultiViewEnv& env(int i) { return *envs_.at(static_cast<size_t>(i)); }
  void set_schedule(const ViewSchedule& s);
  // Every env's state plus the running episode returns and lengths.
  nlohmann::json save_state() const;
  void load_state(const nlohmann::json& s);

 private:
  VecObs allocate() const;
  void write_obs(VecObs& out, int i, const MultiViewObs& o) const;

  std::vector<std::unique_ptr<MultiViewEnv>> envs_;
  std::vector<double> returns_;
  std::vector<int64_t> lengths_;
  ThreadPool pool_;
};

}  // namespace mvrl
