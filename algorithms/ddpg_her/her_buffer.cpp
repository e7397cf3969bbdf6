#include "algorithms/ddpg_her/her_buffer.h"

#include <stdexcept>

namespace mvrl {

HerReplayBuffer::HerReplayBuffer(int64_t capacity, int64_t obs_dim, int64_t goal_dim, int64_t action_dim)
    : capacity_(capacity), obs_dim_(obs_dim), goal_dim_(goal_dim), action_dim_(action_dim) {
  if (capacity <= 0) throw std::invalid_argument("HER buffer: capacity must be positive");
  obs_ = torch::zeros({capacity, obs_dim});
  obs_next_ = torch::zeros({capacity, obs_dim});
  achieved_ = torch::zeros({capacity, goal_dim});
  achieved_next_ = torch::zeros({capacity, goal_dim});
  goal_ = torch::zeros({capacity, goal_dim});
  action_ = torch::zeros({capacity, action_dim});
  ep_start_ = torch::zeros({capacity}, torch::kInt64);
  ep_end_ = torch::zeros({capacity}, torch::kInt64);
}

void HerReplayBuffer::store_episode(const HerEpisode& e) {
  const int64_t T = e.obs.size(0);
  if (T <= 0) return;
  if (T > capacity_)
    throw std::invalid_argument("HER buffer: an episode of " + std::to_string(T) + " transitions does not fit a buffer of " +
                                std::to_string(capacity_));
  auto check = [&](const torch::Tensor& t, int64_t d, const char* name) {
    if (t.dim() != 2 || t.size(0) != T || t.size(1) != d)
      throw std::invalid_argument(std::string("HER buffer: episode ") + name + " must be [" + std::to_string(T) + ", " +
                                  std::to_string(d) + "], got " + c10::str(t.sizes()));
  };
  check(e.obs, obs_dim_, "obs");
  check(e.obs_next, obs_dim_, "obs_next");
  check(e.achieved, goal_dim_, "achieved");
  check(e.achieved_next, goal_dim_, "achieved_next");
  check(e.goal, goal_dim_, "goal");
  check(e.action, action_dim_, "action");
  const auto idx = slots(torch::arange(total_, total_ + T, torch::kInt64));
  obs_.index_copy_(0, idx, e.obs.to(torch::kCPU, torch::kFloat32));
  obs_next_.index_copy_(0, idx, e.obs_next.to(torch::kCPU, torch::kFloat32));
  achieved_.index_copy_(0, idx, e.achieved.to(torch::kCPU, torch::kFloat32));
  achieved_next_.index_copy_(0, idx, e.achieved_next.to(torch::kCPU, torch::kFloat32));
  goal_.index_copy_(0, idx, e.goal.to(torch::kCPU, torch::kFloat32));
  action_.index_copy_(0, idx, e.action.to(torch::kCPU, torch::kFloat32));
  ep_start_.index_fill_(0, idx, total_);
  ep_end_.index_fill_(0, idx, total_ + T);
  total_ += T;
}

std::pair<int64_t, int64_t> HerReplayBuffer::episode_of(int64_t index) const {
  if (index < total_ - size() || index >= total_) throw std::out_of_range("HER buffer: transition not stored");
  const int64_t s = index % capacity_;
  return {ep_start_[s].item<int64_t>(), ep_end_[s].item<int64_t>()};
}

HerBatch HerReplayBuffer::sample(int64_t batch, HerStrategy strategy, int64_t replay_k, const GoalEnv& env,
                                 c10::optional<at::Generator> generator) const {
  const int64_t n = size();
  if (n == 0) throw std::logic_error("HER buffer: sample() before any episode was stored");
  const int64_t oldest = total_ - n;
  HerBatch b;
  b.index = oldest + torch::randint(n, {batch}, generator, torch::TensorOptions().dtype(torch::kInt64));
  const auto s = slots(b.index);
  b.obs = obs_.index_select(0, s);
  b.obs_next = obs_next_.index_select(0, s);
  b.achieved_next = achieved_next_.index_select(0, s);
  b.action = action_.index_select(0, s);
  b.goal = goal_.index_select(0, s);
  const auto start = ep_start_.index_select(0, s).clamp_min(oldest);  // "episode": its stored part
  const auto end = ep_end_.index_select(0, s);
  b.goal_source = torch::full({batch}, -1, torch::kInt64);
  b.relabelled = torch::zeros({batch}, torch::kBool);
  if (strategy != HerStrategy::kNone && replay_k > 0) {
    const double future_p = 1.0 - 1.0 / (1.0 + static_cast<double>(replay_k));
    b.relabelled = torch::rand({batch}, generator, torch::TensorOptions().dtype(torch::kFloat32)) < future_p;
    const auto u = torch::rand({batch}, generator, torch::TensorOptions().dtype(torch::kFloat64));
    torch::Tensor source;
    switch (strategy) {
      case HerStrategy::kFuture:
      // Baselines: future_t = t + 1 + floor(U * (T - t)) over T + 1 achieved goals,
      // i.e. the achieved_next of a transition in [t, end).
        source = b.index + (u * (end - b.index).to(torch::kFloat64)).floor().to(torch::kInt64);
        break;
      case HerStrategy::kFinal:
        source = end - 1;
        break;
      case HerStrategy::kEpisode:
        source = start + (u * (end - start).to(torch::kFloat64)).floor().to(torch::kInt64);
        break;
      case HerStrategy::kNone:
        break;
    }
    source = torch::minimum(source, end - 1);
    b.goal_source = torch::where(b.relabelled, source, b.goal_source);
    const auto hindsight = achieved_next_.index_select(0, slots(source));
    b.goal = torch::where(b.relabelled.unsqueeze(1), hindsight, b.goal);
  }
  b.reward = env.compute_reward(b.achieved_next, b.goal);
  return b;
}

void HerReplayBuffer::save(CheckpointWriter& ckpt, const std::string& prefix) const {
  // The stored transitions oldest first; slots are recomputed from absolute indices.
  const auto s = slots(torch::arange(total_ - size(), total_, torch::kInt64));
  ckpt.add_counter(prefix + "total", total_);
  ckpt.add_tensor(prefix + "obs", obs_.index_select(0, s));
  ckpt.add_tensor(prefix + "obs_next", obs_next_.index_select(0, s));
  ckpt.add_tensor(prefix + "achieved", achieved_.index_select(0, s));
  ckpt.add_tensor(prefix + "achieved_next", achieved_next_.index_select(0, s));
  ckpt.add_tensor(prefix + "goal", goal_.index_select(0, s));
  ckpt.add_tensor(prefix + "action", action_.index_select(0, s));
  ckpt.add_tensor(prefix + "ep_start", ep_start_.index_select(0, s));
  ckpt.add_tensor(prefix + "ep_end", ep_end_.index_select(0, s));
}

void HerReplayBuffer::load(CheckpointReader& ckpt, const std::string& prefix) {
  const int64_t total = ckpt.counter(prefix + "total");
  const auto obs = ckpt.tensor(prefix + "obs");
  const int64_t n = obs.size(0);
  if (n != std::min(total, capacity_) || obs.size(1) != obs_dim_)
    throw CheckpointError("HER buffer in checkpoint does not match this buffer (capacity " + std::to_string(capacity_) +
                          ", obs dim " + std::to_string(obs_dim_) + "): " + std::to_string(n) + " rows of " +
                          std::to_string(obs.size(1)));
  total_ = total;
  const auto s = slots(torch::arange(total_ - n, total_, torch::kInt64));
  obs_.index_copy_(0, s, obs);
  obs_next_.index_copy_(0, s, ckpt.tensor(prefix + "obs_next"));
  achieved_.index_copy_(0, s, ckpt.tensor(prefix + "achieved"));
  achieved_next_.index_copy_(0, s, ckpt.tensor(prefix + "achieved_next"));
  goal_.index_copy_(0, s, ckpt.tensor(prefix + "goal"));
  action_.index_copy_(0, s, ckpt.tensor(prefix + "action"));
  ep_start_.index_copy_(0, s, ckpt.tensor(prefix + "ep_start"));
  ep_end_.index_copy_(0, s, ckpt.tensor(prefix + "ep_end"));
}

}  // namespace mvrl
