// The dataset collector: runs a policy (uniformly random, as the paper) over
// many Pong episodes on a VecEnv and streams Γo frames, actions, rewards and
// episode boundaries to a dataset file (envs/pong/dataset.h), with progress.
//
// Config (mvrl_pong_collect, experiments/configs/pong_dataset_*.json):
//   "name": "pong_dataset_quick", "seed": 0, "episodes": 40,
//   "policy": "random",
//   "env": {an env section: "name": "pong", "options": {...},
//           "views": one view giving [1, H, W] frames in [0, 1], e.g.
//           pong_preprocess; "num_envs", "threads"}
#pragma once

#include <cstdint>
#include <string>

#include "core/config.h"
#include "envs/registry.h"

namespace mvrl::pong {

struct CollectConfig {
  std::string name;
  uint64_t seed = 0;
  int64_t episodes = 0;
  std::string policy = "random";
  EnvConfig env;
};

CollectConfig read_collect_config(ConfigReader& c);  // finishes the reader

struct CollectResult {
  int64_t episodes = 0, frames = 0, bytes = 0, env_steps = 0;
  int64_t terminated = 0, truncated = 0;
  double seconds = 0, mean_return = 0, mean_length = 0;
};

// Writes `file` (replacing it). Exactly `episodes` episodes are written: the
// first ones each env starts, so long episodes are not under-represented.
CollectResult collect_dataset(const CollectConfig& config, const std::string& file, bool show_progress = true);

}  // namespace mvrl::pong
