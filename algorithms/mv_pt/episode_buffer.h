// The multi-view model's data for MV-PT and MV-MB (D_rand and D_RL of the
// paper's algorithms 1 and 2): whole episodes, each with the frames of the
// views that were observed throughout it, and the actions between them.
// Minibatches of sequence windows are drawn per view, so views with more
// data (the policy's view) and views seen only in the random rollouts are
// both trained; the windows of different views need not correspond.
// Windows two views observed together are drawn apart (for L_H).
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include <torch/torch.h>

#include "core/checkpoint.h"
#include "envs/vec_env.h"

namespace mvrl {

struct Episode {
  std::vector<torch::Tensor> frames;  // per view: float [T+1, d], or undefined where the view was not observed
  torch::Tensor actions;              // int64 [T] (discrete) or float [T, A]
  int64_t length() const { return actions.size(0); }
};

// One minibatch of sequence windows, per view: frames [B, L+1, d] and the
// actions between them [B, L] (or [B, L, A]); undefined for views without data.
struct SequenceBatch {
  std::vector<torch::Tensor> frames, actions;
};

class EpisodeBuffer {
 public:
  EpisodeBuffer(std::vector<int64_t> view_dims, bool discrete, int64_t action_dim);

  void add(Episode e);
  int64_t num_episodes() const { return static_cast<int64_t>(episodes_.size()); }
  int64_t num_views() const { return static_cast<int64_t>(dims_.size()); }
  // Transitions held for `view`.
  int64_t transitions(int64_t view) const;
  // Windows of `length` transitions for every view that has episodes at
  // least that long (uniform over all such windows of that view).
  SequenceBatch sample(int64_t batch, int64_t length) const;
  // Frames of views a and b observed at the same steps, [B, d_a] and [B, d_b]
  // (undefined when no episode holds both).
  std::pair<torch::Tensor, torch::Tensor> sample_corresponding(int64_t batch, int64_t a, int64_t b) const;
  // Windows of `length` transitions that views a and b observed together (the
  // same episode and steps), [B, L+1, d_a] and [B, L+1, d_b], uniform over
  // such windows; undefined when no episode holds both views that long.
  std::pair<torch::Tensor, torch::Tensor> sample_corresponding_windows(int64_t batch, int64_t length, int64_t a,
                                                                       int64_t b) const;
  // The view with the most transitions (the policy's view in MV-PT).
  int64_t richest_view() const;
  const std::vector<Episode>& episodes() const { return episodes_; }

  void save(CheckpointWriter& ckpt, const std::string& prefix) const;
  void load(CheckpointReader& ckpt, const std::string& prefix);

 private:
  std::vector<int64_t> dims_;
  bool discrete_;
  int64_t action_dim_;
  std::vector<Episode> episodes_;
};

// Cuts the steps of a VecEnv into episodes: call observe() after every step
// with the observation acted on, the action, and the step. A view is kept in
// an episode only where it was present at every step (and at the last frame).
class EpisodeRecorder {
 public:
  EpisodeRecorder(int num_envs, int num_views) : open_(static_cast<size_t>(num_envs)), views_(num_views) {}
  // Returns the episodes that ended on this step.
  std::vector<Episode> observe(const VecObs& obs, const torch::Tensor& action, const VecStep& step);
  void clear();
  // The episodes still running (their frames and actions so far), so that a
  // resumed run records them whole, as an uninterrupted one does.
  void save(CheckpointWriter& ckpt, const std::string& prefix) const;
  // Restores what save() wrote; returns false (and clears) when `prefix` holds nothing.
  bool load(CheckpointReader& ckpt, const std::string& prefix);

 private:
  struct Open {
    std::vector<std::vector<torch::Tensor>> frames;  // per view, per step
    std::vector<bool> complete;                      // per view: present so far
    std::vector<torch::Tensor> actions;
  };
  void start(Open& o) const;
  std::vector<Open> open_;
  int views_;
};

}  // namespace mvrl
