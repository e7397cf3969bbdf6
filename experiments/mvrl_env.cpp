// mvrl_env: look at and measure the envs.
//   mvrl_env rollout --env NAME --seed S --steps N [--actions FILE] --out traj.csv
//   mvrl_env bench   --env NAME [--num-envs N] [--steps S] [--threads T]
// Both take [--env-config FILE] (an "env" section as in experiment configs)
// and [--option KEY=VALUE] (env options); the default views are the paper's
// two: the original observation and the normalised + 2 dummy + noise 0.1 one.
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include "core/cli.h"
#include "core/device.h"
#include "envs/registry.h"
#include "envs/vec_env.h"

namespace {

using namespace mvrl;

const char* kUsage =
    "usage: mvrl_env rollout --env NAME --seed S [--steps N] [--actions FILE] --out traj.csv\n"
    "       mvrl_env bench   --env NAME [--num-envs N] [--steps S] [--threads T]\n"
    "options for both: --env-config FILE (an \"env\" config section), --option KEY=VALUE (env option)";

struct Args {
  std::string command, env = "cartpole", env_config, actions, out;
  std::vector<std::string> options;
  uint64_t seed = 0;
  int64_t steps = -1;
  int num_envs = 8, threads = 1;
};

int64_t parse_int(const std::string& flag, const std::string& v, int64_t lo) {
  size_t used = 0;
  int64_t x = 0;
  try {
    x = std::stoll(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != v.size() || x < lo)
    throw std::invalid_argument(flag + ": expected an integer >= " + std::to_string(lo) + ", got \"" + v + "\"");
  return x;
}

Args parse(int argc, char** argv) {
  Args a;
  if (argc < 2) throw std::invalid_argument(kUsage);
  a.command = argv[1];
  if (a.command == "--help" || a.command == "-h") {
    std::puts(kUsage);
    std::exit(0);
  }
  if (a.command != "rollout" && a.command != "bench")
    throw std::invalid_argument("unknown command \"" + a.command + "\"\n" + kUsage);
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
    else if (f == "--num-envs") a.num_envs = static_cast<int>(parse_int(f, value(), 1));
    else if (f == "--threads") a.threads = static_cast<int>(parse_int(f, value(), 1));
    else throw std::invalid_argument("unknown option " + f + "\n" + kUsage);
  }
  return a;
}

EnvConfig env_config(const Args& a) {
  json section;
  if (!a.env_config.empty()) {
    section = load_json_file(a.env_config);
    if (section.contains("env")) section = section["env"];
  } else {
    section = {{"name", a.env},
               {"views", json::array({json{{"name", "original"}, {"type", "identity"}},
                                      json{{"name", "noisy"}, {"type", "paper_noisy"}}})}};
  }
  for (const auto& o : a.options) apply_override(section["options"], o);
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
    if (!is.eof()) throw std::invalid_argument(file + ":" + std::to_string(n) + ": not a list of numbers: " + line);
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
  Rng rng(derive_seed(a.seed, 424242));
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
  out << ",reward,terminated,truncated\n";
  int episode = 0;
  for (int64_t t = 0; t < steps; ++t) {
    const Vec act = actions.empty() ? random_action(as, rng) : actions[static_cast<size_t>(t)];
    out << t << ',' << episode;
    for (double s : env->env().state()) out << ',' << s;
    for (const auto& v : obs.views)
      for (float x : v) out << ',' << x;
    for (float x : act) out << ',' << x;
    MultiViewStep s = env->step(act);
    out << ',' << s.reward << ',' << s.terminated << ',' << s.truncated << '\n';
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
  init_runtime(1, "cpu");
  EnvConfig cfg = env_config(a);
  const int64_t steps = a.steps > 0 ? a.steps : 200000;
  using clock = std::chrono::steady_clock;
  // Single env, the plain Env interface (no views), resets included.
  double single_sps, multi_sps, vec_sps;
  {
    auto env = make_env(cfg.name, cfg.options);
    Rng rng(1);
    env->reset(a.seed);
    const Space as = env->spec().action_space;
    const auto t0 = clock::now();
    for (int64_t t = 0; t < steps; ++t) {
      StepResult r = env->step(random_action(as, rng));
      if (r.terminated || r.truncated) env->reset();
    }
    single_sps = steps / std::chrono::duration<double>(clock::now() - t0).count();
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
  }
  json line = {{"env", cfg.name},
               {"views", cfg.view_names.size()},
               {"steps", steps},
               {"single_env_steps_per_s", std::round(single_sps)},
               {"multi_view_env_steps_per_s", std::round(multi_sps)},
               {"vec_env", {{"num_envs", a.num_envs}, {"threads", a.threads}, {"steps_per_s", std::round(vec_sps)}}}};
  std::cout << line.dump() << std::endl;
  return 0;
}

int body(int argc, char** argv) {
  const Args a = parse(argc, argv);
  return a.command == "rollout" ? rollout(a) : bench(a);
}

}  // namespace

int main(int argc, char** argv) { return mvrl::run_main("mvrl_env", body, argc, argv); }
