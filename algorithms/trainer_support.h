// Pieces every agent-owning Trainer needs (PPO, DDPG+HER): its vectorised
// training envs and the summary of where its agents' time went.
#pragma once

#include <memory>
#include <vector>

#include "core/config.h"
#include "envs/registry.h"
#include "envs/vec_env.h"

namespace mvrl {

// `env` must outlive the VecEnv: its factory re-reads the config on resets.
inline std::unique_ptr<VecEnv> make_training_vec_env(const EnvConfig& env, const ViewSchedule& schedule,
                                                     int64_t num_envs) {
  return std::make_unique<VecEnv>([&env, schedule] { return make_multi_view_env(env, schedule); },
                                  static_cast<int>(num_envs), env.threads);
}

// Rollout and update seconds summed over agents (a container of pointers to
// anything with rollout_seconds(), update_seconds() and updates()).
template <class Agents>
json agents_timing(const Agents& agents) {
  double r = 0, u = 0;
  int64_t n = 0;
  for (const auto& a : agents) {
    r += a->rollout_seconds();
    u += a->update_seconds();
    n += a->updates();
  }
  return {{"rollout_s", r}, {"update_s", u}, {"updates", n}, {"seconds_per_update", n ? u / static_cast<double>(n) : 0.0}};
}

}  // namespace mvrl
