// Outside mvrl's tree, against the installed package: an env and a view of
// its own, registered with one line each, then PPO per view on them through
// mvrl's policy-learning experiment (evaluation, logs, checkpoints, plots).
//
//   corridor_ppo OUT_DIR     -> OUT_DIR/run/ppo/seed_0/summary.json, ...
#include <cstdio>
#include <fstream>
#include <stdexcept>

#include "algorithms/policy_learning.h"
#include "core/cli.h"
#include "corridor.h"
#include "envs/registry.h"

using namespace mvrl;
using corridor::Corridor;
using corridor::MirrorView;

namespace {

// Exceptions become one line on stderr and exit status 1 or 2 (run_main).
int body(int argc, char** argv) {
  if (argc != 2) throw std::invalid_argument("usage: corridor_ppo OUT_DIR");
  register_env("corridor", [](ConfigReader&) { return std::make_unique<Corridor>(); });
  register_view("mirror_1d", [](ConfigReader&) { return std::make_unique<MirrorView>(); });

  const std::string dir = argv[1];
  const json config = {
      {"name", "corridor_ppo"},
      {"threads", 1},
      {"env",
       {{"name", "corridor"},
        {"views", {{{"name", "plain"}, {"type", "identity"}}, {{"name", "mirrored"}, {"type", "mirror_1d"}}}}}},
      {"methods", {"ppo"}},
      {"ppo", {{"num_envs", 4}, {"horizon", 64}, {"epochs", 4}, {"minibatch_size", 64}, {"lr", 0.003}}},
      {"total_interactions", 6000},
      {"eval", {{"every", 2000}, {"episodes", 4}, {"num_envs", 2}}},
      {"plot", false}};
  std::ofstream(dir + "/corridor_ppo.json") << config.dump(2);
  ExperimentArgs args;
  args.config_file = dir + "/corridor_ppo.json";
  args.out = dir + "/run";
  args.overwrite = true;
  const int status = run_policy_learning(args);
  const json summary = load_json_file(dir + "/run/ppo/seed_0/summary.json");
  std::printf("final test return: plain %.2f, mirrored %.2f (the best is 0.8)\n",
              summary["final_eval_return"]["plain"].get<double>(), summary["final_eval_return"]["mirrored"].get<double>());
  return status;
}

}  // namespace

int main(int argc, char** argv) { return run_main("corridor_ppo", body, argc, argv); }
