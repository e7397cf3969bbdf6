#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "algorithms/policy_learning_detail.h"
#include "core/signals.h"
#include "core/worker_pool.h"

namespace mvrl::policy_learning {

namespace fs = std::filesystem;

// Data-parallel training runs the PPO agents of "ppo" and "mv-mf" (DD-PPO,
// PpoAgent::set_data_parallel), the DDPG+HER agents of "ddpg-her" and
// "mv-mf-ddpg-her" (DdpgHerAgent::set_data_parallel), and MV-PT with either
// (its agent, and its model fits: LatentModel::set_data_parallel).
void check_data_parallel(const Experiment& x, const ExperimentArgs& args, const DistributedOptions& dist) {
  const std::string world = "WORLD_SIZE=" + std::to_string(dist.world_size);
  if (args.jobs > 1)
    throw std::invalid_argument("--jobs runs separate runs as processes; " + world +
                                " makes processes ranks of one run: use one or the other");
  for (const auto& m : x.methods)
    if (m != "ppo" && m != "mv-mf" && m != "ddpg-her" && m != "mv-mf-ddpg-her" && m != "mv-pt" && m != "mv-pt-ddpg-her")
      throw std::invalid_argument("methods: \"" + m + "\" has no data-parallel training (" + world +
                                  "); it runs \"ppo\", \"mv-mf\", \"ddpg-her\", \"mv-mf-ddpg-her\", \"mv-pt\" and "
                                  "\"mv-pt-ddpg-her\" (--set 'methods=[\"ppo\"]')");
}

// A data-parallel rank > 0: the same runs as rank 0, in lockstep with it
// (each run's collectives), keeping its shard in <run>/rank_<r>/. Rank 0
// holds the lock, writes the configs and summaries and aggregates.
int run_data_parallel_rank(const Experiment& x, const std::string& root, bool resume, bool overwrite) {
  data_parallel_group()->barrier("the run directory opened by rank 0");
  install_stop_handler();
  const std::string mine = "/rank_" + std::to_string(data_parallel_group()->rank());
  for (const auto& m : x.methods)
    for (int64_t s : x.seeds) {
      const std::string dir = run_dir_of(root, m, s);
      // Rank 0 says which runs an earlier session finished (it holds their summaries).
      if (data_parallel_group()->from_main(0.0, "which runs are done") > 0) continue;
      // On a filesystem of its own (another machine), an earlier run's shard
      // is this rank's to clear: its stale checkpoints would win a later resume.
      if (!resume && fs::exists(dir + mine) && !fs::is_empty(dir + mine)) {
        if (!overwrite)
          throw std::invalid_argument(dir + mine + " holds an earlier run's shard; pass --overwrite (as rank 0 does)");
        fs::remove_all(dir + mine);
      }
      const RunOutcome o = run_one(x, m, s, dir, resume);
      if (o.stopped) return 130;
    }
  return 0;
}

// One run of a --jobs parent, in its own process: the parent holds the run
// directory's lock and has written config.json. Exits 0 when the run is done
// or failed on a non-finite loss (its summary.json says which), 130 when stopped.
int run_worker(const Experiment& x, const std::string& root, const std::string& which) {
  const size_t colon = which.rfind(':');
  const std::string method = colon == std::string::npos ? "" : which.substr(0, colon);
  if (std::find(x.methods.begin(), x.methods.end(), method) == x.methods.end())
    throw std::invalid_argument("--worker " + which + ": expected METHOD:SEED with a method of the config");
  const int64_t seed = parse_int_flag("--worker", which.substr(colon + 1), INT64_MIN, INT64_MAX);
  if (std::find(x.seeds.begin(), x.seeds.end(), seed) == x.seeds.end())
    throw std::invalid_argument("--worker " + which + ": seed " + std::to_string(seed) + " is not in the config's seeds");
  install_stop_handler();
  stop_with_parent();
  const RunOutcome o = run_one(x, method, seed, run_dir_of(root, method, seed), /*resume=*/true);
  return o.stopped ? 130 : 0;
}

// --jobs: every run without a summary.json, as a child process of this
// executable (run_worker), at most `jobs` at a time. The caller then
// aggregates from the runs' summary.json files, as a resumed run does, so
// the experiment's summary and plots are those of a serial run.
int run_in_parallel(const Experiment& x, const std::string& root, int jobs) {
  std::vector<WorkerTask> tasks;
  const std::string exe = self_executable();
  for (const auto& m : x.methods)
    for (int64_t s : x.seeds) {
      const std::string dir = run_dir_of(root, m, s);
      if (fs::exists(dir + "/summary.json")) continue;
      fs::create_directories(dir);
      tasks.push_back({m + " seed " + std::to_string(s),
                       {exe, "--resume", root, "--worker", m + ":" + std::to_string(s)},
                       dir + "/worker.log"});
    }
  return run_experiment_jobs(tasks, jobs, x.threads, root);
}

}  // namespace mvrl::policy_learning
