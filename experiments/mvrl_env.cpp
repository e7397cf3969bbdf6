// mvrl_env: look at and measure the envs.
//   mvrl_env rollout --env NAME --seed S --steps N [--actions FILE] --out traj.csv
//   mvrl_env bench   --env NAME [--num-envs N] [--steps S] [--threads T]
//   mvrl_env frames  --env pong [--views all|original,mirror,...] --steps N --out DIR
//   mvrl_env frames  --env hopper|racecar|parking|cartpole --steps N --out DIR   (render(): PNGs + a video)
// All take [--env-config FILE] (an "env" section as in experiment configs),
// [--option KEY=VALUE] (env options), the shorthands each env declares for
// its options (envs/registry.cpp: Hopper's --init-joints, RACECAR's --ball)
// and [--views NAME,...]: the views the env builds by name, by default the
// paper's two (the original observation and the normalised + 2 dummy +
// noise 0.1 one; for Pong "all", the five image views of appendix C.1).

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iostream>
#include <sstream>

#include "core/cli.h"
#include "core/device.h"
#include "core/progress.h"
#include "core/run_dir.h"
#include "envs/frames.h"
#include "envs/registry.h"
#include "envs/vec_env.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

namespace {

using namespace mvrl;

const char* kUsage =
    "usage: mvrl_env rollout --env NAME --seed S [--steps N] [--actions FILE] --out traj.csv\n"
    "       mvrl_env bench   --env NAME [--num-envs N] [--steps S] [--threads T]\n"
    "       mvrl_env frames  --env pong [--views all|NAME,NAME...] --steps N --out DIR [--seed S]\n"
    "       mvrl_env frames  --env hopper|racecar|parking|... --steps N --out DIR [--seed S]   (render() frames)\n"
    "options for all: --env-config FILE (an \"env\" config section), --option KEY=VALUE (env option),\n"
    "  --views NAME,NAME... (vector envs: original, noisy or all, the default; Pong: all, the default,\n"
    "  or original, transposed, hswapped, inverse, mirror)";

// The usage, with the shorthands each registered env declares.
std::string usage() {
  std::string u = kUsage;
  for (const auto& name : env_names())
    for (const auto& f : env_flags(name)) u += "\n  " + f.flag + " " + f.help + " (" + name + ": options." + f.option + ")";
  return u;
}

struct Args {
  std::string command, env = "cartpole", env_config, actions, out, views = "all";
  std::vector<std::string> options;
  // Flags this tool does not know, in order: the env's shorthands, checked
  // once the env is known (--env may come after them).
  std::vector<std::pair<std::string, std::string>> env_flags;
  uint64_t seed = 0;
  int64_t steps = -1;
  int num_envs = 8, threads = 1;
};

int64_t parse_int(const std::string& flag, const std::string& v, int64_t lo) {
  return parse_int_flag(flag, v, lo, INT64_MAX);
}

// Whether a registered env declares `flag` (which env: checked once --env is known).
bool declared_by_some_env(const std::string& flag) {
  for (const auto& name : env_names())
    for (const auto& f : env_flags(name))
      if (f.flag == flag) return true;
  return false;
}

Args parse(int argc, char** argv) {
  Args a;
  if (argc < 2) throw std::invalid_argument("missing command: rollout, bench or frames (see --help)");
  a.command = argv[1];
  if (a.command == "--help" || a.command == "-h") {
    std::puts(usage().c_str());
    std::exit(0);
  }
  if (a.command != "rollout" && a.command != "bench" && a.command != "frames")
    throw std::invalid_argument("unknown command \"" + a.command + "\" (see --help)");
  for (int i = 2; i < argc; ++i) {
    const std::string f = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(f + ": missing value");
      return argv[++i];
    };
    if (f == "--env") a.env = value();
    else if (f == "--env-config") a.env_config = value();
    else if (f == "--option") a.options.push_back(value());
    else if (f == "--seed") a.seed = static_cast<uint64_t>(parse_int(f, value(), 0));
    else if (f == "--steps") a.steps = parse_int(f, value(), 1);
    else if (f == "--actions") a.actions = value();
    else if (f == "--out") a.out = value();
    else if (f == "--views") a.views = value();
    else if (f == "--num-envs") a.num_envs = static_cast<int>(parse_int(f, value(), 1));
    else if (f == "--threads") a.threads = static_cast<int>(parse_int(f, value(), 1));
    else if (declared_by_some_env(f)) a.env_flags.emplace_back(f, value());
    else throw std::invalid_argument("unknown option " + f + " (see --help)");
  }
  return a;
}

// "all" or "original,mirror" -> the env's view objects of those names.
json views_json(const std::string& env, const std::string& list) {
  std::vector<std::string> names;
  std::stringstream ss(list);
  for (std::string n; std::getline(ss, n, ',');)
    if (!n.empty()) names.push_back(n);
  if (names.empty()) throw std::invalid_argument("--views: expected \"all\" or a comma list of view names");
  (void)env_flags(env);  // an unknown env is named as such, not as a --views error
  try {
    return named_views(env, names);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("--views: ") + e.what());
  }
}

// The env's own shorthand for each flag left over from parse().
void apply_env_flags(const Args& a, const std::string& env, json& options) {
  const std::vector<EnvFlag> declared = env_flags(env);
  for (const auto& [flag, text] : a.env_flags) {
    const auto it = std::find_if(declared.begin(), declared.end(), [&](const EnvFlag& d) { return d.flag == flag; });
    if (it == declared.end()) {
      std::string known;
      for (const auto& d : declared) known += (known.empty() ? "" : ", ") + d.flag;
      throw std::invalid_argument("unknown option " + flag + " (env \"" + env + "\" declares " +
                                  (known.empty() ? std::string("no flags of its own") : known) + "; see --help)");
    }
    apply_env_flag(options, *it, text);
  }
}

EnvConfig env_config(const Args& a) {
  json section;
  if (!a.env_config.empty()) {
    section = load_config_file(a.env_config);
    if (section.contains("env")) section = section["env"];
  } else {
    section = {{"name", a.env}, {"views", views_json(a.env, a.views)}};
  }
  if (!section.contains("options") || section["options"].is_null()) section["options"] = json::object();
  for (const auto& o : a.options) apply_override(section["options"], o);
  if (!a.env_flags.empty()) {
    if (!section.contains("name") || !section["name"].is_string())
      throw std::invalid_argument("--env-config: the env section has no \"name\" to read " + a.env_flags[0].first +
                                  " against");
    apply_env_flags(a, section["name"].get<std::string>(), section["options"]);
  }
  section["num_envs"] = a.num_envs;
  section["threads"] = a.threads;
  ConfigReader r(section, "env");
  return read_env_config(r);
}

std::vector<Vec> read_actions(const std::string& file, const Space& space) {
  std::ifstream in(file);
  if (!in) throw std::invalid_argument("--actions: cannot open " + file);
  std::vector<Vec> out;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    for (auto& c : line)
      if (c == ',') c = ' ';
    std::istringstream is(line);
    Vec a;
    float x;
    while (is >> x) a.push_back(x);
    if (!is.eof())
      throw std::invalid_argument(file + ":" + std::to_string(n) + ": not a list of numbers: " + line.substr(0, 80));
    const std::string bad = space.check(a, false);
    if (!bad.empty()) throw std::invalid_argument(file + ":" + std::to_string(n) + ": bad action: " + bad);
    out.push_back(a);
  }
  if (out.empty()) throw std::invalid_argument(file + ": no actions in file");
  return out;
}

Vec random_action(const Space& s, Rng& rng) {
  if (s.is_discrete()) return {static_cast<float>(rng.integer(s.n))};
  Vec a(static_cast<size_t>(s.flat_size()));
  for (size_t i = 0; i < a.size(); ++i) {
    const double lo = std::isfinite(s.low[i]) ? s.low[i] : -1.0, hi = std::isfinite(s.high[i]) ? s.high[i] : 1.0;
    a[i] = static_cast<float>(rng.uniform(lo, hi));
  }
  return a;
}

int rollout(const Args& a) {
  if (a.out.empty()) throw std::invalid_argument("rollout: --out FILE is required");
  EnvConfig cfg = env_config(a);
  auto env = make_multi_view_env(cfg);
  const Space& as = env->action_space();
  std::vector<Vec> actions;
  if (!a.actions.empty()) actions = read_actions(a.actions, as);
  const int64_t steps = a.steps > 0 ? a.steps : (actions.empty() ? 100 : static_cast<int64_t>(actions.size()));
  if (!actions.empty() && static_cast<int64_t>(actions.size()) < steps)
    throw std::invalid_argument("--actions: " + a.actions + " has " + std::to_string(actions.size()) +
                                " actions, --steps asks for " + std::to_string(steps));
  Rng rng(derive_seed(a.seed, RngStream::kEnvToolActions));
  std::ofstream out(a.out);
  if (!out) throw std::invalid_argument("--out: cannot write " + a.out);
  out.precision(9);
  MultiViewObs obs = env->reset(a.seed);
  const size_t ns = env->env().state().size();
  out << "step,episode";
  for (size_t k = 0; k < ns; ++k) out << ",state_" << k;
  for (int j = 0; j < env->num_views(); ++j)
    for (int64_t k = 0; k < env->view_spaces()[j].flat_size(); ++k) out << ",obs_" << env->view_names()[j] << "_" << k;
  for (int64_t k = 0; k < as.flat_size(); ++k) out << ",action_" << k;
  out << ",reward,terminated,truncated";
  // The env's step info (for Hopper: each reward term), named by the first step.
  std::vector<std::string> info_keys;
  int episode = 0;
  for (int64_t t = 0; t < steps; ++t) {
    const Vec act = actions.empty() ? random_action(as, rng) : actions[static_cast<size_t>(t)];
    // Every value round-trips: 17 significant digits for the doubles (state,
    // reward), 9 for the floats (views, actions).
    std::ostringstream row;
    row.precision(17);
    row << t << ',' << episode;
    for (double s : env->env().state()) row << ',' << s;
    row.precision(9);
    for (const auto& v : obs.views)
      for (float x : v) row << ',' << x;
    for (float x : act) row << ',' << x;
    row.precision(17);
    MultiViewStep s = env->step(act);
    if (t == 0) {
      for (const auto& kv : s.info) {
        info_keys.push_back(kv.first);
        out << ',' << kv.first;
      }
      out << '\n';
    }
    row << ',' << s.reward << ',' << s.terminated << ',' << s.truncated;
    for (const auto& k : info_keys) {
      const auto it = s.info.find(k);
      row << ',' << (it == s.info.end() ? std::nan("") : it->second);
    }
    out << row.str() << '\n';
    obs = s.obs;
    if (s.terminated || s.truncated) {
      ++episode;
      obs = env->reset();
    }
  }
  std::fprintf(stderr, "wrote %lld steps (%d finished episodes) to %s\n", static_cast<long long>(steps), episode,
               a.out.c_str());
  return 0;
}

int bench(const Args& a) {
  EnvConfig cfg = env_config(a);
  if (const EnvBenchmark own = env_benchmark(cfg.name)) {
    std::cout << own(cfg, EnvBenchOptions{a.steps, a.num_envs, a.threads, a.seed}).dump() << std::endl;
    return 0;
  }
  const int64_t steps = a.steps > 0 ? a.steps : 200000;
  using clock = std::chrono::steady_clock;
  // Single env, the plain Env interface (no views), resets included.
  double single_sps, single_cpu_sps, multi_sps, vec_sps, vec_in_place_sps;
  {
    auto env = make_env(cfg.name, cfg.options);
    Rng rng(1);
    env->reset(a.seed);
    const Space as = env->spec().action_space;
    const auto t0 = clock::now();
    const std::clock_t c0 = std::clock();
    for (int64_t t = 0; t < steps; ++t) {
      StepResult r = env->step(random_action(as, rng));
      if (r.terminated || r.truncated) env->reset();
    }
    single_sps = steps / std::chrono::duration<double>(clock::now() - t0).count();
    // Per CPU second as well: on a shared machine wall time also counts other jobs.
    single_cpu_sps = steps / (static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC);
  }
  {
    auto env = make_multi_view_env(cfg);
    Rng rng(1);
    env->reset(a.seed);
    const Space as = env->action_space();
    const auto t0 = clock::now();
    for (int64_t t = 0; t < steps; ++t) {
      MultiViewStep r = env->step(random_action(as, rng));
      if (r.terminated || r.truncated) env->reset();
    }
    multi_sps = steps / std::chrono::duration<double>(clock::now() - t0).count();
  }
  {
    VecEnv vec([&] { return make_multi_view_env(cfg); }, a.num_envs, a.threads);
    vec.reset(a.seed);
    const Space as = vec.action_space();
    const int64_t iters = std::max<int64_t>(1, steps / a.num_envs);
    torch::Tensor actions = as.is_discrete() ? torch::randint(as.n, {iters, a.num_envs}, torch::kInt64)
                                             : torch::rand({iters, a.num_envs, as.flat_size()}) * 2 - 1;
    const auto t0 = clock::now();
    for (int64_t t = 0; t < iters; ++t) vec.step(actions[t]);
    vec_sps = iters * a.num_envs / std::chrono::duration<double>(clock::now() - t0).count();
    // The in-place path a rollout uses: the same actions as float rows, read
    // where they lie, results in the VecEnv's own buffers.
    const torch::Tensor rows = actions.to(torch::kFloat32).reshape({iters, -1}).contiguous();
    const float* rp = rows.data_ptr<float>();
    const int64_t width = rows.size(1);
    vec.reset_in_place(a.seed);
    const auto t1 = clock::now();
    for (int64_t t = 0; t < iters; ++t) vec.step_in_place(rp + t * width);
    vec_in_place_sps = iters * a.num_envs / std::chrono::duration<double>(clock::now() - t1).count();
  }
  json line = {{"env", cfg.name},
               {"views", cfg.view_names.size()},
               {"steps", steps},
               {"single_env_steps_per_s", std::round(single_sps)},
               {"single_env_steps_per_cpu_s", std::round(single_cpu_sps)},
               {"multi_view_env_steps_per_s", std::round(multi_sps)},
               {"vec_env",
                {{"num_envs", a.num_envs},
                 {"threads", a.threads},
                 {"steps_per_s", std::round(vec_sps)},
                 {"in_place_steps_per_s", std::round(vec_in_place_sps)}}}};
  std::cout << line.dump() << std::endl;
  return 0;
}

// Any env that can render(): one PNG per step and a video, random actions.
int render_frames(const Args& a, const EnvConfig& cfg) {
  auto env = make_env(cfg.name, cfg.options);
  const int64_t steps = a.steps > 0 ? a.steps : 200;
  Rng rng(derive_seed(a.seed, RngStream::kEnvToolActions));
  env->reset(a.seed);
  cv::Mat first = env->render();
  if (first.empty()) throw std::invalid_argument("frames: env \"" + cfg.name + "\" cannot render");
  make_dirs(a.out);
  const std::string video_file = a.out + "/" + cfg.name + ".avi";
  cv::VideoWriter video(video_file, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30.0, first.size());
  if (!video.isOpened()) throw std::runtime_error("frames: cannot write " + video_file + " (OpenCV MJPG writer)");
  Progress progress("frames", steps, "frames");
  for (int64_t t = 0; t < steps; ++t) {
    cv::Mat bgr;
    cv::cvtColor(env->render(), bgr, cv::COLOR_RGB2BGR);
    char name[64];
    std::snprintf(name, sizeof name, "/frame_%05lld.png", static_cast<long long>(t));
    if (!cv::imwrite(a.out + name, bgr)) throw std::runtime_error("frames: cannot write " + a.out + name);
    video.write(bgr);
    StepResult s = env->step(random_action(env->spec().action_space, rng));
    if (s.terminated || s.truncated) env->reset();
    progress.update(t + 1);
  }
  progress.finish();
  video.release();
  std::fprintf(stderr, "wrote %lld PNG frames and %s\n", static_cast<long long>(steps), video_file.c_str());
  return 0;
}

// Envs with image views (Pong's five): the env's render() with every image
// view beside it, one PNG per step and a video of the render; other envs: render_frames.
int frames(const Args& a) {
  if (a.out.empty()) throw std::invalid_argument("frames: --out DIR is required");
  EnvConfig cfg = env_config(a);
  auto env = make_multi_view_env(cfg);
  const auto& spaces = env->view_spaces();
  if (std::none_of(spaces.begin(), spaces.end(), is_image_view)) return render_frames(a, cfg);
  const int64_t steps = a.steps > 0 ? a.steps : 200;
  Rng rng(derive_seed(a.seed, RngStream::kEnvToolActions));
  MultiViewObs obs = env->reset(a.seed);
  const cv::Mat first = env->env().render();
  if (first.empty()) throw std::invalid_argument("frames: env \"" + cfg.name + "\" cannot render");
  const cv::Size video_size(2 * first.cols, 2 * first.rows);
  make_dirs(a.out);
  const std::string video_file = a.out + "/" + cfg.name + ".avi";
  // 15 observations a second (for Pong real time at frame skip 4, 60 Hz); doubled in size for viewing.
  cv::VideoWriter video(video_file, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 15.0, video_size);
  if (!video.isOpened()) throw std::runtime_error("frames: cannot write " + video_file + " (OpenCV MJPG writer)");
  Progress progress("frames", steps, "frames");
  for (int64_t t = 0; t < steps; ++t) {
    const cv::Mat raw = env->env().render();
    char name[64];
    std::snprintf(name, sizeof name, "/frame_%05lld.png", static_cast<long long>(t));
    if (!cv::imwrite(a.out + name, frame_with_views(raw, obs, *env)))
      throw std::runtime_error("frames: cannot write " + a.out + name);
    cv::Mat bgr, big;
    cv::cvtColor(raw, bgr, cv::COLOR_RGB2BGR);
    cv::resize(bgr, big, video_size, 0, 0, cv::INTER_NEAREST);
    video.write(big);
    MultiViewStep s = env->step(random_action(env->action_space(), rng));
    obs = s.terminated || s.truncated ? env->reset() : s.obs;
    progress.update(t + 1);
  }
  progress.finish();
  video.release();
  std::fprintf(stderr, "wrote %lld PNG frames and %s\n", static_cast<long long>(steps), video_file.c_str());
  return 0;
}

int body(int argc, char** argv) {
  const Args a = parse(argc, argv);
  init_runtime(1, "cpu");
  if (a.command == "frames") return frames(a);
  return a.command == "rollout" ? rollout(a) : bench(a);
}

}  // namespace

int main(int argc, char** argv) { return mvrl::run_main("mvrl_env", body, argc, argv); }
