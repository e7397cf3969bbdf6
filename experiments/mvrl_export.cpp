// mvrl_export: a trained run's policy for one view as a TorchScript file.
//
//   mvrl_export RUN_DIR [--method M] [--seed S] [--view V] [--checkpoint FILE] --out policy.pt
//
// The module's forward(views: List[Tensor], present: Tensor) -> Tensor gives
// the deterministic action for a batch (algorithms/policy_export.h); load
// it with torch.jit.load (Python) or torch::jit::load (C++).
#include <cstdio>
#include <optional>
#include <string>

#include "algorithms/policy_export.h"
#include "algorithms/trained_run.h"
#include "core/cli.h"
#include "core/runtime.h"

using namespace mvrl;

namespace {

const char* kUsage =
    "usage: mvrl_export RUN_DIR [--method M] [--seed S] [--view NAME|INDEX] [--checkpoint FILE] --out policy.pt\n"
    "Writes the policy a trained mvrl_policy_learning run tests VIEW with (default view 0) as TorchScript:\n"
    "forward(views: List[Tensor], present: Tensor) -> deterministic actions for a batch.\n";

int body(int argc, char** argv) {
  std::string run_dir, method, view, checkpoint, out;
  std::optional<uint64_t> seed;
  for (int i = 1; i < argc; ++i) {
    const std::string f = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(f + ": missing value");
      return argv[++i];
    };
    if (f == "--help" || f == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (f == "--method") method = value();
    else if (f == "--seed") seed = static_cast<uint64_t>(parse_int_flag(f, value(), 0, INT64_MAX));
    else if (f == "--view") view = value();
    else if (f == "--checkpoint") checkpoint = value();
    else if (f == "--out") out = value();
    else if (!f.empty() && f[0] == '-') throw std::invalid_argument("unknown option " + f + " (see --help)");
    else if (run_dir.empty()) run_dir = f;
    else throw std::invalid_argument("unexpected argument \"" + f + "\": one RUN_DIR only (see --help)");
  }
  if (run_dir.empty()) throw std::invalid_argument("missing RUN_DIR (see --help)");
  if (out.empty()) throw std::invalid_argument("--out FILE is required");
  init_runtime(1, "cpu");
  TrainedRun run = load_trained_run(find_run_dir(run_dir, method, seed), checkpoint);
  const int v = view.empty() ? 0 : view_index(view, run.env.view_names, "--view");
  auto probe = make_multi_view_env(run.env);
  export_policy(run.trainer->policy_for_view(v), probe->view_spaces(), probe->action_space(), run.env.view_names, out);
  std::printf("wrote %s: %s (seed %llu, %lld interactions) in view %s; forward(views, present) takes the views",
              out.c_str(), run.method.c_str(), static_cast<unsigned long long>(run.seed),
              static_cast<long long>(run.trainer->interactions()), run.env.view_names[static_cast<size_t>(v)].c_str());
  for (size_t j = 0; j < run.env.view_names.size(); ++j)
    std::printf("%s %s %s", j ? "," : "", run.env.view_names[j].c_str(), probe->view_spaces()[j].describe().c_str());
  std::printf("\n");
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return run_main("mvrl_export", body, argc, argv); }
