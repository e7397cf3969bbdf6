// Minibatches of frame sequences from a Pong dataset, for the multi-view
// model (paper appendix C.1): B sequences of L+1 consecutive frames, never
// crossing an episode boundary, seen through any of the paper's views.
//   corresponding mode: every view shows the same B sequences, transformed;
//   non-corresponding mode: each view draws its own B sequences.
// Windows are drawn uniformly over all valid (episode, start) pairs.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "core/rng.h"
#include "envs/pong/dataset.h"
#include "envs/views/image_views.h"

namespace mvrl::pong {

struct SequenceBatch {
  // One entry per view, in the loader's view order.
  std::vector<torch::Tensor> frames;   // float [B, L+1, 1, H, W] in [0, 1]
  std::vector<torch::Tensor> actions;  // int64 [B, L]: actions[b][t] is taken at frame t
  std::vector<torch::Tensor> rewards;  // float [B, L]: the reward that follows actions[b][t]
  std::vector<torch::Tensor> episode;  // int64 [B]: the episode of each sequence
  std::vector<torch::Tensor> start;    // int64 [B]: its first frame within the episode
};

class SequenceLoader {
 public:
  // views: paper view names (pong::paper_view_names(): original, transposed,
  // hswapped, inverse, mirror), e.g. {"original", "transposed"}.
  SequenceLoader(std::shared_ptr<const DatasetReader> data, std::vector<std::string> views, bool corresponding = true);

  // Throws std::invalid_argument when no episode has length + 1 frames.
  SequenceBatch sample(int batch, int length, Rng& rng) const;

  // The number of distinct windows of `length` + 1 frames.
  int64_t num_windows(int length) const;
  const std::vector<std::string>& views() const { return views_; }
  const DatasetReader& data() const { return *data_; }

 private:
  void fill_view(size_t view, const std::vector<int64_t>& episodes, const std::vector<int64_t>& starts, int length,
                 SequenceBatch& out) const;

  std::shared_ptr<const DatasetReader> data_;
  std::vector<std::string> views_;
  std::vector<ImageTransform> transforms_;
  bool corresponding_;
};

}  // namespace mvrl::pong
