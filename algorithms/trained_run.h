// A policy-learning run loaded back: its resolved config, its env and its
// trainer at a checkpoint, for whatever acts with a trained policy
// (mvrl_obs_stats, the Python module's mvrl.load_policy).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "algorithms/trainer.h"

namespace mvrl {

struct TrainedRun {
  std::string dir;         // the method/seed run directory
  json config;             // its config.json
  std::string method;
  uint64_t seed = 0;
  EnvConfig env;
  std::unique_ptr<Trainer> trainer;
  std::string checkpoint;  // the file the trainer was loaded from
};

// The method/seed run directory under `path`: `path` itself when it is one
// (its config.json names a method), else <path>/<method>/seed_<seed>, where
// the method or the seed may be left out when the experiment has only one.
// Throws std::invalid_argument naming what is missing or ambiguous.
std::string find_run_dir(const std::string& path, const std::string& method = "",
                         std::optional<uint64_t> seed = std::nullopt);

// A view by name or index ("noisy", "1"); `what` names the input in the error.
int view_index(const std::string& view, const std::vector<std::string>& names, const std::string& what);

// Builds the run's trainer and loads `checkpoint` (default: the latest).
TrainedRun load_trained_run(const std::string& run_dir, const std::string& checkpoint = "");

}  // namespace mvrl
