// Envs by name, and the "env" section of an experiment config:
//   "env": {
//     "name": "cartpole",
//     "options": {"version": "v0"},            // the env's own settings
//     "views": [{"name": "original", "type": "identity"},
//               {"name": "noisy", "type": "paper_noisy", "noise_std": 0.1}],
//     "schedule": {"mode": "all", "dropout": 0.0},
//     "num_envs": 8, "threads": 1
//   }
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/config.h"
#include "envs/multi_view_env.h"

namespace mvrl {

using EnvFactory = std::function<std::unique_ptr<Env>(ConfigReader& options)>;
void register_env(const std::string& name, EnvFactory factory);
std::vector<std::string> env_names();
// Reads (and finishes) the env's options object.
std::unique_ptr<Env> make_env(const std::string& name, ConfigReader& options);
std::unique_ptr<Env> make_env(const std::string& name, const json& options = json::object());

struct EnvConfig {
  std::string name;
  json options = json::object();  // resolved
  json views = json::array();     // resolved view objects
  std::vector<std::string> view_names;
  ViewSchedule schedule;
  int num_envs = 1;           // "num_envs", when given
  bool num_envs_set = false;  // whether it was (methods with their own count refuse a different one)
  int threads = 1;
};

// Parses and validates the section (it builds one env, so errors in the
// options or views are reported with their JSON paths now, not later).
EnvConfig read_env_config(ConfigReader& c);
ViewSchedule read_schedule(ConfigReader& c, int num_views);

std::unique_ptr<MultiViewEnv> make_multi_view_env(const EnvConfig& config);
// The same env with one schedule replaced (e.g. evaluation in one view).
std::unique_ptr<MultiViewEnv> make_multi_view_env(const EnvConfig& config, const ViewSchedule& schedule);

}  // namespace mvrl
