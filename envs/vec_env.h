// Many copies of one multi-view env stepped together, written once for every
// env: actions in, batched tensors out, automatic reset at episode end (the
// returned observation is then the new episode's first; the terminal one is
// in final_obs), and per-episode return and length.
#pragma once

#include <functional>
#include <memory>
#include <optional>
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
  // Returns new tensors, the caller's to keep. Without a seed (Gymnasium's
  // reset(seed=None)) every env continues its own random streams; an env
  // never reset before starts as with seed 0.
  VecObs reset(std::optional<uint64_t> seed, int64_t first_index = 0);
  // actions: int64 [N] (or [N, 1]) for a Discrete action space, float [N, A]
  // for a Box (other dtypes are converted). Returns new tensors.
  VecStep step(const torch::Tensor& actions);

  // As EnvPool: the results are written into buffers allocated once and
  // returned by reference, with no allocation and no copy per step. The
  // observations are double-buffered: those returned by one call stay valid
  // through the next call (so a rollout can read the previous and the new
  // observation side by side) and are overwritten by the one after. Reward,
  // flags, final_obs and episodes are valid until the next call. Copy what
  // you keep longer. final_obs rows of envs that did not end are zero.
  const VecObs& reset_in_place(uint64_t seed, int64_t first_index = 0);
  const VecStep& step_in_place(const torch::Tensor& actions);
  // Actions as num_envs rows of the action width (a Discrete action is its
  // index as a float), read in place.
  const VecStep& step_in_place(const float* actions);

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
  // Where a batch of observations is written: one row per env.
  struct ObsRows {
    std::vector<float*> views;
    std::vector<int64_t> view_size;
    uint8_t* present = nullptr;
    int64_t* active = nullptr;
  };
  VecObs allocate(bool zero) const;
  ObsRows rows_of(VecObs& o) const;
  void write_obs(const ObsRows& out, int i, const MultiViewObs& o) const;
  void clear_row(const ObsRows& out, int i) const;
  // The batch's actions as rows of floats: `actions` itself when it is
  // already a contiguous CPU float tensor, else converted into scratch.
  const float* action_rows(const torch::Tensor& actions);
  void reset_rows(std::optional<uint64_t> seed, int64_t first_index, const ObsRows& rows);
  // Checks every action, steps every env and writes the results.
  void step_rows(const float* actions, const ObsRows& obs, const ObsRows& final_obs, float* reward,
                 bool* terminated, bool* truncated, std::vector<EpisodeEnd>& episodes);
  void ensure_buffers();

  std::vector<std::unique_ptr<MultiViewEnv>> envs_;
  std::vector<char> was_reset_;  // env i has been reset (so a seedless reset continues its streams)
  std::vector<double> returns_;
  std::vector<int64_t> lengths_;
  ThreadPool pool_;
  int64_t action_width_ = 1;
  // Per env, reused every step.
  std::vector<Vec> actions_;
  std::vector<MultiViewStep> steps_;
  std::vector<EpisodeEnd> ends_;
  std::vector<uint8_t> ended_;
  std::vector<float> converted_actions_;
  torch::Tensor converted_keepalive_;
  // The in-place buffers: two steps whose observations alternate and whose
  // other tensors are shared.
  bool buffers_ready_ = false;
  VecStep buffers_[2];
  ObsRows obs_rows_[2], final_rows_;
  int current_ = 0;
  std::vector<uint8_t> final_written_;
};

}  // namespace mvrl
