// PpoAgent's internals for the tests (PpoAgent befriends this struct):
// one collect() or update() at a time, and a rollout's env shards.
#pragma once

#include "algorithms/ppo/ppo_agent.h"

namespace mvrl {
struct PpoAgentTestAccess {
  static PpoAgent::Rollout collect(PpoAgent& a, ScalarWriter& log) { return a.collect(log, 0); }
  static PpoStats update(PpoAgent& a, const PpoAgent::Rollout& r) { return a.update(r); }
  static ActorCritic& model(PpoAgent& a) { return a.model_; }
  static void set_shuffle(PpoAgent& a, std::function<torch::Tensor(int64_t)> f) { a.shuffle_ = std::move(f); }
  // Rank r's shard of a rollout of N envs: envs [r*N/W, (r+1)*N/W).
  static PpoAgent::Rollout shard(const PpoAgent::Rollout& r, int rank, int world) {
    const int64_t n = r.rewards.size(1) / world, from = rank * n;
    auto cut = [&](const torch::Tensor& x) { return x.slice(1, from, from + n).contiguous(); };
    PpoAgent::Rollout out;
    out.obs = cut(r.obs), out.actions = cut(r.actions), out.log_probs = cut(r.log_probs), out.values = cut(r.values);
    out.rewards = cut(r.rewards), out.terminated = cut(r.terminated), out.ended = cut(r.ended);
    out.next_values = cut(r.next_values), out.starts = cut(r.starts);
    out.advantages = cut(r.advantages), out.returns = cut(r.returns);
    return out;
  }
};
}  // namespace mvrl
