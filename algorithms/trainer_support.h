// What every agent-owning Trainer needs (PPO, DDPG+HER): its vectorised
// training envs (where its agents' time went: agent.h's agents_timing).
#pragma once

#include <memory>
#include <vector>

#include "core/config.h"
#include "envs/registry.h"
#include "envs/vec_env.h"

namespace mvrl {

// `env` must outlive the VecEnv: its factory holds a reference to the config.
inline std::unique_ptr<VecEnv> make_training_vec_env(const EnvConfig& env, const ViewSchedule& schedule,
                                                     int64_t num_envs) {
  return std::make_unique<VecEnv>([&env, schedule] { return make_multi_view_env(env, schedule); },
                                  static_cast<int>(num_envs), env.threads);
}

}  // namespace mvrl
