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
#include <utility>
#include <vector>

#include "core/config.h"
#include "envs/multi_view_env.h"

namespace mvrl {

using EnvFactory = std::function<std::unique_ptr<Env>(ConfigReader& options)>;

// A command-line shorthand an env declares for one of its options: tools
// such as mvrl_env accept `FLAG a,b,c` for `options.OPTION = [a, b, c]`,
// exactly `count` finite numbers.
struct EnvFlag {
  std::string flag;    // "--init-joints"
  std::string option;  // "init_joints"
  size_t count = 1;
  std::string help;  // "q1,q2,q3: the hopper's start angles"
};

// The views a tool builds by name for an env (mvrl_env --views a,b): view
// objects ({"name", "type", ...}) for the names; throws std::invalid_argument
// naming the known names. An env without its own gets the paper's vector
// views: "original" (identity) and "noisy" (paper_noisy).
using NamedViews = std::function<json(const std::vector<std::string>& names)>;

// Planning in a model (MV-MB, the GP and MLP baselines) scores predicted
// observations with the env's task model (envs/task_model.h).
struct TaskModel;
enum class TaskReward;
using TaskModelFactory = std::function<TaskModel(TaskReward reward)>;

struct EnvConfig;
// What `mvrl_env bench` is asked for (steps <= 0: the benchmark's own default).
struct EnvBenchOptions {
  int64_t steps = 0;
  int num_envs = 1;
  int threads = 1;
  uint64_t seed = 0;
};
// An env's own throughput benchmark, one JSON line's content, for envs whose
// cost lies apart from the generic env/VecEnv loop (Pong: the game alone).
using EnvBenchmark = std::function<json(const EnvConfig& config, const EnvBenchOptions& options)>;

struct EnvRegistration {
  EnvRegistration() = default;
  EnvRegistration(EnvFactory make, std::vector<EnvFlag> flags = {}, NamedViews views = {},
                  std::vector<std::string> default_views = {"original", "noisy"})
      : make(std::move(make)), flags(std::move(flags)), views(std::move(views)),
        default_views(std::move(default_views)) {}
  EnvRegistration& with_task_model(TaskModelFactory f) {
    task_model = std::move(f);
    return *this;
  }
  EnvRegistration& with_benchmark(EnvBenchmark f) {
    benchmark = std::move(f);
    return *this;
  }
  EnvFactory make;
  std::vector<EnvFlag> flags;
  NamedViews views;  // empty: the paper's vector views
  std::vector<std::string> default_views{"original", "noisy"};
  TaskModelFactory task_model;  // empty: the env cannot be planned in
  EnvBenchmark benchmark;       // empty: mvrl_env bench's generic loop
};

void register_env(const std::string& name, EnvFactory factory);
void register_env(const std::string& name, EnvRegistration registration);
std::vector<std::string> env_names();
std::vector<EnvFlag> env_flags(const std::string& name);
// The env's task model factory (empty when it has none); throws for an unknown env.
TaskModelFactory env_task_model(const std::string& name);
// The env's own benchmark (empty when it has none); throws for an unknown env.
EnvBenchmark env_benchmark(const std::string& name);
// Sets options[flag.option] from FLAG's text ("0.1,-0.2,0"); errors name the flag.
void apply_env_flag(json& options, const EnvFlag& flag, const std::string& text);
// The view objects of an env section for the names ({} = the env's defaults).
json named_views(const std::string& env_name, const std::vector<std::string>& names);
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
