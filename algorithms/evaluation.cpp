#include "algorithms/evaluation.h"

#include <cmath>
#include <algorithm>
#include <numeric>

#include "core/signals.h"
#include "envs/goal_env.h"

namespace mvrl {

torch::Tensor RandomPolicy::act(const VecObs& obs, bool) {
  const int64_t n = obs.active.size(0);
  if (space_.is_discrete()) return torch::randint(space_.n, {n}, torch::kInt64);
  auto lo = torch::tensor(space_.low), hi = torch::tensor(space_.high);
  lo = torch::where(torch::isfinite(lo), lo, torch::full_like(lo, -1.0));
  hi = torch::where(torch::isfinite(hi), hi, torch::full_like(hi, 1.0));
  return lo + (hi - lo) * torch::rand({n, space_.flat_size()});
}

double EvalResult::mean_return() const {
  if (returns.empty()) return 0.0;
  return std::accumulate(returns.begin(), returns.end(), 0.0) / static_cast<double>(returns.size());
}

double EvalResult::success_rate() const {
  if (successes.empty()) return std::nan("");
  return std::accumulate(successes.begin(), successes.end(), 0.0) / static_cast<double>(successes.size());
}

double EvalResult::std_return() const {
  if (returns.size() < 2) return 0.0;
  const double m = mean_return();
  double s = 0;
  for (double r : returns) s += (r - m) * (r - m);
  return std::sqrt(s / static_cast<double>(returns.size()));
}

EvalResult evaluate(Policy& policy, const EnvConfig& env, const ViewSchedule& schedule, int episodes,
                    uint64_t seed, int num_envs, bool deterministic) {
  num_envs = std::max(1, std::min(num_envs, episodes));
  VecEnv vec([&] { return make_multi_view_env(env, schedule); }, num_envs, env.threads);
  EvalResult result;
  // Env i runs episodes i, i + num_envs, ...; only the first `episodes` count.
  int assigned = num_envs;
  struct Done {
    int episode;
    double ret;
    int64_t length;
    double success;
    bool operator<(const Done& o) const { return episode < o.episode; }
  };
  std::vector<Done> done;
  std::vector<int> episode_of(static_cast<size_t>(num_envs));
  for (int i = 0; i < num_envs; ++i) episode_of[static_cast<size_t>(i)] = i;
  VecObs obs = vec.reset(seed);
  torch::NoGradGuard no_grad;
  policy.episode_start(torch::ones({num_envs}, torch::kBool));
  while (static_cast<int>(done.size()) < episodes) {
    if (stop_requested()) {
      result.interrupted = true;
      return result;
    }
    VecStep s = vec.step(policy.act(obs, deterministic));
    torch::Tensor starts = torch::zeros({num_envs}, torch::kBool);
    for (const auto& e : s.episodes) {
      int& ep = episode_of[static_cast<size_t>(e.env)];
      if (ep < episodes) done.push_back({ep, e.ret, e.length, episode_success(vec, e.env)});
      ep = assigned++;
      starts[e.env] = true;
    }
    obs = std::move(s.obs);
    if (!s.episodes.empty()) policy.episode_start(starts);
  }
  std::sort(done.begin(), done.end());
  bool reports_success = true;
  for (const auto& d : done) {
    result.returns.push_back(d.ret);
    result.lengths.push_back(d.length);
    reports_success = reports_success && d.success >= 0;
  }
  if (reports_success)
    for (const auto& d : done) result.successes.push_back(d.success);
  return result;
}

}  // namespace mvrl
