#include "algorithms/mv_pt/random_rollouts.h"

#include <algorithm>

#include "algorithms/policy.h"
#include "core/distributed.h"
#include "core/progress.h"

namespace mvrl {

int64_t gather_random_rollouts(const EnvConfig& env, int64_t all_policy_episodes, int64_t all_other_episodes,
                               int64_t policy_view, uint64_t seed, EpisodeBuffer& buffer, DataParallelGroup* group) {
  const int64_t world = group ? group->world_size() : 1, rank = group ? group->rank() : 0;
  auto share = [&](int64_t n) { return n / world + (rank < n % world ? 1 : 0); };
  const int64_t policy_episodes = share(all_policy_episodes), other_episodes = share(all_other_episodes);
  torch::NoGradGuard no_grad;
  VecEnv vec([&env] { return make_multi_view_env(env, ViewSchedule::all()); }, 1, 1);
  RandomPolicy policy(vec.action_space());
  EpisodeRecorder recorder(1, vec.num_views());
  VecObs obs = vec.reset(seed);
  const int64_t episodes = std::max(policy_episodes, other_episodes);
  int64_t done = 0, steps = 0;
  Progress::report_activity("random rollouts 0/" + std::to_string(episodes));
  while (done < episodes) {
    const torch::Tensor a = policy.act(obs, false);
    VecStep s = vec.step(a);
    ++steps;
    for (Episode& e : recorder.observe(obs, a, s)) {
      for (int64_t v = 0; v < vec.num_views(); ++v) {
        const bool keep = v == policy_view ? done < policy_episodes : done < other_episodes;
        if (!keep) e.frames[static_cast<size_t>(v)] = torch::Tensor();
      }
      buffer.add(std::move(e));
      ++done;
      // Once per episode, not per step: the note's string costs more than a step of Cartpole.
      Progress::report_activity("random rollouts " + std::to_string(done) + "/" + std::to_string(episodes));
    }
    obs = std::move(s.obs);
  }
  return group ? static_cast<int64_t>(group->sum(static_cast<double>(steps), "the random rollouts' steps")) : steps;
}

std::vector<int64_t> transitions_per_view(const EpisodeBuffer& buffer, DataParallelGroup* group) {
  std::vector<int64_t> out;
  for (int64_t v = 0; v < buffer.num_views(); ++v) out.push_back(buffer.transitions(v));
  if (!group) return out;
  torch::Tensor n = torch::tensor(out, torch::kFloat64);
  group->all_reduce_sum(n, "the model data's transitions per view");
  for (size_t v = 0; v < out.size(); ++v) out[v] = static_cast<int64_t>(n[static_cast<int64_t>(v)].item<double>());
  return out;
}

}  // namespace mvrl
