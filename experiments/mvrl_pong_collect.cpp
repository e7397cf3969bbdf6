// mvrl_pong_collect CONFIG [--set a.b=v]... [--out DIR]
// Collects the Pong dataset for model learning (paper appendix C.1): a random
// policy over many episodes, Γo frames streamed to DIR/dataset.mvds (default
// DIR: runs/<name>), with DIR/config.json and, at the end, DIR/summary.json.

#include <cstdio>

#include "core/cli.h"
#include "core/run_dir.h"
#include "core/runtime.h"
#include "envs/pong/collect.h"

namespace {

const char* kUsage = "usage: mvrl_pong_collect CONFIG.json [--set KEY.PATH=VALUE]... [--out DIR [--overwrite]] [--check]";

int body(int argc, char** argv) {
  using namespace mvrl;
  const ExperimentArgs args = parse_experiment_args(argc, argv, kUsage);
  if (!args.resume.empty()) throw std::invalid_argument("--resume: a collection restarts; a killed one's file stays readable");
  const json config = load_experiment_config(args);
  ConfigReader reader(config);
  const pong::CollectConfig x = pong::read_collect_config(reader);
  if (args.check) {
    std::printf("%s: ok (%lld episodes)\n", x.name.c_str(), static_cast<long long>(x.episodes));
    return 0;
  }
  init_runtime(1, "cpu");
  const std::string root = args.out.empty() ? "runs/" + x.name : args.out;
  const auto lock = open_run_dir(root, /*resume=*/false, args.overwrite);
  RunDir run(root);
  write_json_atomic(run.config_file(), reader.resolved());
  const std::string file = run.sub("dataset.mvds");
  const pong::CollectResult r = pong::collect_dataset(x, file);
  const json summary = {{"dataset", file},
                        {"episodes", r.episodes},
                        {"frames", r.frames},
                        {"bytes", r.bytes},
                        {"env_steps", r.env_steps},
                        {"terminated", r.terminated},
                        {"truncated", r.truncated},
                        {"mean_return", r.mean_return},
                        {"mean_length", r.mean_length},
                        {"seconds", r.seconds},
                        {"frames_per_s", r.frames / r.seconds}};
  write_json_atomic(run.summary_file(), summary);
  std::printf("%s\n", summary.dump().c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return mvrl::run_main("mvrl_pong_collect", body, argc, argv); }
