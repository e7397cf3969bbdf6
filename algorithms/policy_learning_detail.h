// The policy-learning experiment's parts, shared by its three files:
// policy_learning.cpp (the experiment: the config in, the summary and plots
// out), policy_learning_run.cpp (one method and seed through the run loop)
// and policy_learning_parallel.cpp (--jobs workers and data-parallel ranks).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/cli.h"
#include "core/config.h"
#include "core/distributed.h"
#include "envs/multi_view_env.h"
#include "envs/registry.h"

namespace mvrl::policy_learning {

struct EvalConfig {
  int64_t every = 0;
  int episodes = 10;
  int num_envs = 5;
  bool deterministic = true;
};

// Sensor robustness after training: test episodes with every view observed
// while view `view`'s sensor fails with probability p per step.
struct RobustnessConfig {
  int view = 0;
  std::vector<double> p;  // empty: not run
  SensorFailure failure = SensorFailure::kZeros;
  int episodes = 10;
};

struct Experiment {
  std::string name;
  std::vector<int64_t> seeds;
  int threads = 1;
  std::string device;
  EnvConfig env;
  std::vector<std::string> methods;
  std::map<std::string, json> method_sections;  // raw, validated per run
  int64_t total_interactions = 0;
  double env_threshold = 0;  // the env's reward threshold, or "solved_return"
  double solved_success = 0;  // > 0: solved once every view's test success rate reaches it
  EvalConfig eval;
  int64_t checkpoint_every = 0;
  double checkpoint_minutes = 10;  // also a checkpoint whenever this much time has passed (0: off)
  bool plot = true;
  bool plot_logx = false;  // interactions on a log axis (the paper's figure 5)
  RobustnessConfig robustness;
  json resolved;
};

// The experiment's config, validated (method sections are validated when built).
Experiment read_experiment(const json& config);

struct RunOutcome {
  json summary;
  bool stopped = false;
  bool failed = false;  // a non-finite loss; summary says where
  int64_t trained = 0;  // interactions this process ran (not those a resumed checkpoint held)
};

// One method and seed through the run loop, in `dir` (resume: continue from
// its newest checkpoint). On a data-parallel rank > 0 its shard goes to
// dir/rank_<r>/ and the outcome has no summary.
RunOutcome run_one(const Experiment& x, const std::string& method, int64_t seed, const std::string& dir,
                   bool resume);

// root/<method>/seed_<seed>
std::string run_dir_of(const std::string& root, const std::string& method, int64_t seed);

// policy_learning_parallel.cpp: the methods and flags data-parallel training
// takes (throws naming the problem); a rank > 0's part of the experiment; a
// --jobs worker (one run); the --jobs parent's pool. Each returns an exit code.
void check_data_parallel(const Experiment& x, const ExperimentArgs& args, const DistributedOptions& dist);
int run_data_parallel_rank(const Experiment& x, const std::string& root, bool resume, bool overwrite);
int run_worker(const Experiment& x, const std::string& root, const std::string& which);
int run_in_parallel(const Experiment& x, const std::string& root, int jobs);

}  // namespace mvrl::policy_learning
