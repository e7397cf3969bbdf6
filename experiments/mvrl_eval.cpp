// mvrl_eval: test episodes of a trained policy-learning run, with a video.
//
//   mvrl_eval RUN_DIR [--method M] [--seed S] [--view V] [--episodes N] [--failure P]
//             [--checkpoint FILE] [--video FILE.avi|.mp4] [--frame FILE.png [--frame-step K]]
//             [--record-env E] [--threads T] [--json FILE]
//
// Loads the run's final checkpoint (or FILE) and runs its test protocol:
// per view, N episodes (default: the run's eval.episodes) on the run's test
// envs and seeds, so without --failure the returns are the run's own final
// test returns. --failure P: the tested view's sensor fails with probability
// P per step. --video / --frame: the first test episode of the view (of the
// first view when none is named) drawn with render() and the image views;
// --record-env E: the first episode of test env E instead (the test runs
// min(eval.num_envs, N) envs and E must be below that, so it is test
// episode E above).
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>

#include "algorithms/episode_video.h"
#include "algorithms/evaluation.h"
#include "algorithms/trained_run.h"
#include "core/cli.h"
#include "core/runtime.h"

using namespace mvrl;

namespace {

const char* kUsage =
    "usage: mvrl_eval RUN_DIR [--method M] [--seed S] [--view NAME|INDEX] [--episodes N] [--failure P]\n"
    "                 [--checkpoint FILE] [--video FILE.avi|FILE.mp4] [--frame FILE.png [--frame-step K]]\n"
    "                 [--record-env E] [--threads T] [--json FILE]\n"
    "Test episodes of a trained mvrl_policy_learning run (the final checkpoint unless --checkpoint),\n"
    "with the run's test envs and seeds; prints the return per view. RUN_DIR is the experiment's\n"
    "run directory (--method/--seed pick one of its runs) or one METHOD/seed_S directory.\n"
    "--video/--frame draw the first episode of test env 0, or of test env E with --record-env E.\n";

struct Args {
  std::string run_dir, method, view, checkpoint, video, frame, json_file;
  std::optional<uint64_t> seed;
  int episodes = 0;  // 0: the run's eval.episodes
  double failure = 0.0;
  int64_t frame_step = -1;
  int64_t record_env = -1;  // -1: test env 0
  int threads = 1;
};

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string f = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(f + ": missing value");
      return argv[++i];
    };
    if (f == "--help" || f == "-h") {
      std::fputs(kUsage, stdout);
      std::exit(0);
    } else if (f == "--method") a.method = value();
    else if (f == "--seed") a.seed = static_cast<uint64_t>(parse_int_flag(f, value(), 0, INT64_MAX));
    else if (f == "--view") a.view = value();
    else if (f == "--episodes") a.episodes = static_cast<int>(parse_int_flag(f, value(), 1, 1000000));
    else if (f == "--failure") a.failure = parse_number_flag(f, value(), 0.0, 1.0);
    else if (f == "--checkpoint") a.checkpoint = value();
    else if (f == "--video") a.video = value();
    else if (f == "--frame") a.frame = value();
    else if (f == "--frame-step") a.frame_step = parse_int_flag(f, value(), 0, INT64_MAX);
    else if (f == "--record-env") a.record_env = parse_int_flag(f, value(), 0, INT64_MAX);
    else if (f == "--threads") a.threads = static_cast<int>(parse_int_flag(f, value(), 1, 256));
    else if (f == "--json") a.json_file = value();
    else if (!f.empty() && f[0] == '-') throw std::invalid_argument("unknown option " + f + " (see --help)");
    else if (a.run_dir.empty()) a.run_dir = f;
    else throw std::invalid_argument("unexpected argument \"" + f + "\": one RUN_DIR only (see --help)");
  }
  if (a.run_dir.empty()) throw std::invalid_argument("missing RUN_DIR (see --help)");
  if (a.frame_step >= 0 && a.frame.empty()) throw std::invalid_argument("--frame-step needs --frame FILE.png");
  if (a.record_env >= 0 && a.frame.empty() && a.video.empty())
    throw std::invalid_argument("--record-env needs --video FILE or --frame FILE.png");
  return a;
}

int body(int argc, char** argv) {
  const Args a = parse(argc, argv);
  init_runtime(a.threads, "cpu");
  TrainedRun run = load_trained_run(find_run_dir(a.run_dir, a.method, a.seed), a.checkpoint);
  const auto& names = run.env.view_names;
  const json eval = run.config.value("eval", json::object());
  const int episodes = a.episodes > 0 ? a.episodes : eval.value("episodes", 10);
  const int num_envs = eval.value("num_envs", 5);  // the defaults of policy_learning_run.cpp
  const bool deterministic = eval.value("deterministic", true);
  // evaluate() runs min(num_envs, episodes) envs; env E's first episode is test episode E.
  const int test_envs = std::min(num_envs, episodes);
  if (a.record_env >= test_envs)
    throw std::invalid_argument("--record-env " + std::to_string(a.record_env) + ": the test runs " +
                                std::to_string(test_envs) + " envs (eval.num_envs " + std::to_string(num_envs) +
                                ", " + std::to_string(episodes) + " episodes), so E must be below " +
                                std::to_string(test_envs));
  std::vector<int> views;
  if (!a.view.empty()) views.push_back(view_index(a.view, names, "--view"));
  else
    for (int j = 0; j < static_cast<int>(names.size()); ++j) views.push_back(j);

  std::printf("%s, seed %llu, %lld interactions (%s)\n", run.method.c_str(), static_cast<unsigned long long>(run.seed),
              static_cast<long long>(run.trainer->interactions()), run.checkpoint.c_str());
  std::printf("| view | episodes | mean return | std | min | max | mean length |\n| --- | --- | --- | --- | --- | --- | --- |\n");
  json out = {{"run_dir", run.dir}, {"method", run.method}, {"seed", run.seed}, {"checkpoint", run.checkpoint},
              {"interactions", run.trainer->interactions()}, {"failure", a.failure}, {"views", json::object()}};
  // The run's test schedule of view v, with its sensor failing as --failure asks.
  auto test_schedule = [&](int v) {
    ViewSchedule schedule = run.trainer->eval_schedule(v);
    if (a.failure > 0) {
      schedule.dropout = a.failure;
      schedule.dropout_views = {v};
    }
    return schedule;
  };
  for (int v : views) {
    const ViewSchedule schedule = test_schedule(v);
    // The run's own test seeds (algorithms/policy_learning_run.cpp).
    const uint64_t seed = derive_seed(run.seed, RngStream::kEvalEnvs, static_cast<uint64_t>(v));
    const EvalResult r = evaluate(run.trainer->policy_for_view(v), run.env, schedule, episodes, seed, num_envs,
                                  deterministic);
    if (r.interrupted) throw std::runtime_error("stopped before the test episodes finished");
    double lo = r.returns.front(), hi = r.returns.front(), length = 0;
    for (double x : r.returns) lo = std::min(lo, x), hi = std::max(hi, x);
    for (int64_t l : r.lengths) length += static_cast<double>(l) / static_cast<double>(r.lengths.size());
    std::printf("| %s | %d | %.2f | %.2f | %.2f | %.2f | %.1f |\n", names[static_cast<size_t>(v)].c_str(), episodes,
                r.mean_return(), r.std_return(), lo, hi, length);
    out["views"][names[static_cast<size_t>(v)]] = {{"mean_return", r.mean_return()}, {"std_return", r.std_return()},
                                                   {"returns", r.returns}, {"lengths", r.lengths}};
  }
  if (!a.video.empty() || !a.frame.empty()) {
    const int v = views.front();
    const ViewSchedule schedule = test_schedule(v);
    EpisodeVideoOptions o;
    o.video_file = a.video;
    o.png_file = a.frame;
    o.png_step = a.frame_step;
    o.caption = run.method + ", view " + names[static_cast<size_t>(v)];
    const int64_t env_index = std::max<int64_t>(a.record_env, 0);
    o.env_index = env_index;
    const EpisodeVideo e = record_episode(run.trainer->policy_for_view(v), run.env, schedule,
                                          derive_seed(run.seed, RngStream::kEvalEnvs, static_cast<uint64_t>(v)), o,
                                          deterministic);
    std::printf("recorded the first episode of test env %lld in view %s: return %.2f over %lld steps%s%s%s%s\n",
                static_cast<long long>(env_index), names[static_cast<size_t>(v)].c_str(), e.ret,
                static_cast<long long>(e.length),
                a.video.empty() ? "" : ", video ", a.video.c_str(), a.frame.empty() ? "" : ", frame ", a.frame.c_str());
    out["recorded"] = {
        {"view", names[static_cast<size_t>(v)]}, {"env", env_index}, {"return", e.ret}, {"length", e.length}};
  }
  if (!a.json_file.empty()) {
    std::ofstream f(a.json_file);
    if (!(f << out.dump(2) << '\n')) throw std::invalid_argument("--json: cannot write " + a.json_file);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return run_main("mvrl_eval", body, argc, argv); }
