#include "envs/pong/sequence_loader.h"

#include <algorithm>
#include <stdexcept>

#include "envs/views/pong_views.h"

namespace mvrl::pong {

SequenceLoader::SequenceLoader(std::shared_ptr<const DatasetReader> data, std::vector<std::string> views,
                               bool corresponding)
    : data_(std::move(data)), views_(std::move(views)), corresponding_(corresponding) {
  if (!data_) throw std::invalid_argument("SequenceLoader: no dataset");
  if (views_.empty()) throw std::invalid_argument("SequenceLoader: no views");
  for (const auto& v : views_) transforms_.push_back(paper_view_transform(v));
  if (data_->height() != data_->width())
    for (ImageTransform t : transforms_)
      if (t == ImageTransform::Transpose)
        throw std::invalid_argument("SequenceLoader: the transposed view needs square frames");
}

int64_t SequenceLoader::num_windows(int length) const {
  int64_t n = 0;
  for (int64_t e = 0; e < data_->num_episodes(); ++e) n += std::max<int64_t>(0, data_->episode(e).num_frames - length);
  return n;
}

SequenceBatch SequenceLoader::sample(int batch, int length, Rng& rng) const {
  if (batch < 1 || length < 1) throw std::invalid_argument("SequenceLoader: batch and length must be >= 1");
  // Valid windows per episode, cumulated: window k lies in the first episode whose cumulated count exceeds k.
  std::vector<int64_t> cum;
  cum.reserve(static_cast<size_t>(data_->num_episodes()));
  int64_t total = 0;
  for (int64_t e = 0; e < data_->num_episodes(); ++e) {
    total += std::max<int64_t>(0, data_->episode(e).num_frames - length);
    cum.push_back(total);
  }
  if (total == 0)
    throw std::invalid_argument("SequenceLoader: no episode in " + data_->file() + " has " +
                                std::to_string(length + 1) + " frames (" + std::to_string(data_->num_episodes()) +
                                " episodes)");
  auto draw = [&](std::vector<int64_t>& episodes, std::vector<int64_t>& starts) {
    episodes.resize(static_cast<size_t>(batch));
    starts.resize(static_cast<size_t>(batch));
    for (int b = 0; b < batch; ++b) {
      const int64_t k = rng.integer(total);
      const int64_t e = std::upper_bound(cum.begin(), cum.end(), k) - cum.begin();
      episodes[static_cast<size_t>(b)] = e;
      starts[static_cast<size_t>(b)] = k - (e == 0 ? 0 : cum[static_cast<size_t>(e - 1)]);
    }
  };
  SequenceBatch out;
  std::vector<int64_t> episodes, starts;
  for (size_t v = 0; v < views_.size(); ++v) {
    if (v == 0 || !corresponding_) draw(episodes, starts);
    fill_view(v, episodes, starts, length, out);
  }
  return out;
}

void SequenceLoader::fill_view(size_t view, const std::vector<int64_t>& episodes, const std::vector<int64_t>& starts,
                               int length, SequenceBatch& out) const {
  const int64_t B = static_cast<int64_t>(episodes.size()), T = length + 1;
  const int64_t H = data_->height(), W = data_->width(), fs = H * W;
  int64_t oh = 0, ow = 0;
  transformed_shape(transforms_[view], 1, H, W, oh, ow);
  torch::Tensor frames = torch::empty({B, T, 1, oh, ow}, torch::kFloat32);
  torch::Tensor actions = torch::empty({B, length}, torch::kInt64);
  torch::Tensor rewards = torch::empty({B, length}, torch::kFloat32);
  float* fp = frames.data_ptr<float>();
  int64_t* ap = actions.data_ptr<int64_t>();
  float* rp = rewards.data_ptr<float>();
  std::vector<float> plain(static_cast<size_t>(fs));
  for (int64_t b = 0; b < B; ++b) {
    const EpisodeView& e = data_->episode(episodes[static_cast<size_t>(b)]);
    const int64_t s = starts[static_cast<size_t>(b)];
    for (int64_t t = 0; t < T; ++t) {
      const uint8_t* q = e.frames + (s + t) * fs;
      for (int64_t k = 0; k < fs; ++k) plain[static_cast<size_t>(k)] = dequantize(q[k]);
      transform_image(transforms_[view], plain.data(), fp + (b * T + t) * fs, 1, H, W);
    }
    for (int64_t t = 0; t < length; ++t) {
      ap[b * length + t] = e.actions[s + t];
      rp[b * length + t] = e.rewards[s + t];
    }
  }
  out.frames.push_back(frames);
  out.actions.push_back(actions);
  out.rewards.push_back(rewards);
  out.episode.push_back(torch::tensor(episodes, torch::kInt64));
  out.start.push_back(torch::tensor(starts, torch::kInt64));
}

}  // namespace mvrl::pong
