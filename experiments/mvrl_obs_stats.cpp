// mvrl_obs_stats: per-dimension mean and std of an env's base observation,
// measured from rollouts, and what the paper's noisy view keeps of each
// dimension's signal under a choice of normalisation.
//
//   mvrl_obs_stats --env NAME [--option KEY=VALUE]... [--episodes N] [--seed S]
//                  [--policy-run RUN_DIR] [--noise-std 0.1] [--out stats.json]
//
// Random: uniform actions. --policy-run: a finished method/seed run directory
// (runs/<experiment>/<method>/seed_<s>) whose view 0 is the identity view; its
// trained view-0 policy acts (deterministically) and the base observations
// it visits are measured. The env then comes from the run's config.
//
// The noisy view is (x - m) / s + noise: dimension i keeps the fraction
// r2 = v / (v + noise_std^2) of its variance as signal, v = var_D(x_i) / s_i^2,
// where D is the state distribution (random or policy) and (m, s) the
// normalisation (the env's current one, random-measured, policy-measured,
// or pooled: the equal mixture of the random and policy distributions).

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>

#include "algorithms/evaluation.h"
#include "algorithms/trainer.h"
#include "algorithms/trained_run.h"
#include "core/checkpoint.h"
#include "core/cli.h"
#include "core/resume.h"
#include "core/run_dir.h"
#include "envs/registry.h"

namespace {

using namespace mvrl;

const char* kUsage =
    "usage: mvrl_obs_stats --env NAME [--option KEY=VALUE]... [--episodes N] [--seed S]\n"
    "                      [--policy-run RUN_DIR] [--noise-std X] [--out FILE.json]";

struct Args {
  std::string env = "cartpole", policy_run, out;
  std::vector<std::string> options;
  int episodes = 100;
  uint64_t seed = 0;
  double noise_std = 0.1;
};

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string f = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(f + ": missing value (see --help)");
      return argv[++i];
    };
    if (f == "--help" || f == "-h") {
      std::puts(kUsage);
      std::exit(0);
    } else if (f == "--env") a.env = value();
    else if (f == "--option") a.options.push_back(value());
    else if (f == "--episodes") a.episodes = static_cast<int>(parse_int_flag(f, value(), 1, 1000000));
    else if (f == "--seed") a.seed = static_cast<uint64_t>(parse_int_flag(f, value(), 0, INT64_MAX));
    else if (f == "--policy-run") a.policy_run = value();
    else if (f == "--noise-std") a.noise_std = parse_number_flag(f, value(), 0.0, 1e6);
    else if (f == "--out") a.out = value();
    else throw std::invalid_argument("unknown option " + f + " (see --help)");
  }
  return a;
}

// Welford per dimension over the rows of view 0 that the policy acts on.
class RecordingPolicy : public Policy {
 public:
  explicit RecordingPolicy(Policy& inner) : inner_(inner) {}
  torch::Tensor act(const VecObs& obs, bool deterministic) override {
    const torch::Tensor x = obs.views[0].reshape({obs.views[0].size(0), -1}).to(torch::kFloat64);
    const auto acc = x.accessor<double, 2>();
    if (mean_.empty()) {
      mean_.assign(static_cast<size_t>(x.size(1)), 0.0);
      m2_.assign(mean_.size(), 0.0);
    }
    for (int64_t r = 0; r < x.size(0); ++r) {
      count_ += 1;
      for (size_t i = 0; i < mean_.size(); ++i) {
        const double d = acc[r][static_cast<int64_t>(i)] - mean_[i];
        mean_[i] += d / count_;
        m2_[i] += d * (acc[r][static_cast<int64_t>(i)] - mean_[i]);
      }
    }
    return inner_.act(obs, deterministic);
  }
  void episode_start(const torch::Tensor& starts) override { inner_.episode_start(starts); }

  json stats() const {
    std::vector<double> sd;
    for (double m2 : m2_) sd.push_back(count_ > 1 ? std::sqrt(m2 / (count_ - 1)) : 0.0);
    return {{"steps", count_}, {"mean", mean_}, {"std", sd}};
  }

 private:
  Policy& inner_;
  std::vector<double> mean_, m2_;
  double count_ = 0;
};

json measure(Policy& policy, const EnvConfig& env, const ViewSchedule& schedule, int episodes, uint64_t seed,
             json& returns) {
  RecordingPolicy rec(policy);
  const EvalResult r = evaluate(rec, env, schedule, episodes, seed, 1, /*deterministic=*/true);
  returns = r.mean_return();
  json s = rec.stats();
  s["episodes"] = episodes;
  s["mean_return"] = r.mean_return();
  return s;
}

// r2 of each dimension for state spread `spread` (std under D) and normalising std `scale`.
std::vector<double> kept_signal(const std::vector<double>& spread, const std::vector<double>& scale, double noise) {
  std::vector<double> r2;
  for (size_t i = 0; i < spread.size(); ++i) {
    const double v = scale[i] > 0 ? (spread[i] / scale[i]) * (spread[i] / scale[i]) : 0.0;
    r2.push_back(v + noise * noise > 0 ? v / (v + noise * noise) : 0.0);
  }
  return r2;
}

std::vector<double> doubles(const json& j) { return j.get<std::vector<double>>(); }

int body(int argc, char** argv) {
  const Args a = parse(argc, argv);
  json env_json;
  std::unique_ptr<Trainer> trainer;
  EnvConfig run_env;  // the policy acts in its run's env, with all its views (MV-MF reads every view)
  if (!a.policy_run.empty()) {
    TrainedRun run;
    try {
      run = load_trained_run(a.policy_run);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string("--policy-run: ") + e.what());
    }
    env_json = run.config["env"];
    const auto& views = env_json.at("views");
    if (views.empty() || views[0].value("type", "") != "identity")
      throw std::invalid_argument("--policy-run: the run's view 0 must be the identity view, to measure the base "
                                  "observation its policy visits");
    run_env = run.env;
    trainer = std::move(run.trainer);
    const std::string latest = run.checkpoint;
    std::fprintf(stderr, "policy: %s (%lld interactions)\n", latest.c_str(),
                 static_cast<long long>(trainer->interactions()));
  } else {
    env_json = {{"name", a.env}, {"options", parse_key_values(a.options, "--option")}};
  }
  // Only the base observation: view 0 as the identity.
  env_json["views"] = json::array({{{"name", "original"}, {"type", "identity"}}});
  env_json["schedule"] = {{"mode", "all"}};
  ConfigReader env_reader(env_json, "env");
  const EnvConfig env = read_env_config(env_reader);
  auto probe = make_multi_view_env(env);
  const EnvSpec& spec = probe->spec();

  json out = {{"env", env_json}, {"noise_std", a.noise_std}};
  torch::manual_seed(a.seed);
  RandomPolicy random(probe->action_space());
  json ret;
  out["random"] = measure(random, env, ViewSchedule::fixed(0), a.episodes, derive_seed(a.seed, RngStream::kObsStatsRandom), ret);
  std::fprintf(stderr, "random: %d episodes, mean return %.2f\n", a.episodes, ret.get<double>());
  if (trainer) {
    // View 0 (the identity) is recorded; the schedule is the one the run evaluates view 0 with.
    out["policy"] = measure(trainer->policy_for_view(0), run_env, trainer->eval_schedule(0), a.episodes, derive_seed(a.seed, RngStream::kObsStatsPolicy), ret);
    out["policy_run"] = a.policy_run;
    std::fprintf(stderr, "policy: %d episodes, mean return %.2f\n", a.episodes, ret.get<double>());
  }

  // The noise-to-signal table: rows = dimensions, columns = (normalisation, state distribution).
  const size_t n = doubles(out["random"]["std"]).size();
  std::vector<double> current(n, 1.0);
  for (size_t i = 0; i < n && i < spec.obs_std.size(); ++i) current[i] = spec.obs_std[i];
  json table = json::object();
  std::vector<std::pair<std::string, std::vector<double>>> scales{{"env", current},
                                                                    {"random", doubles(out["random"]["std"])}};
  if (trainer) {
    scales.push_back({"policy", doubles(out["policy"]["std"])});
    // The equal mixture of the random and the policy state distributions:
    // what a view must carry both while the model learns from random
    // rollouts and where the trained agent goes.
    const auto mr = doubles(out["random"]["mean"]), sr = doubles(out["random"]["std"]);
    const auto mp = doubles(out["policy"]["mean"]), sp = doubles(out["policy"]["std"]);
    std::vector<double> pm, ps;
    for (size_t i = 0; i < mr.size(); ++i) {
      const double d = 0.5 * (mr[i] - mp[i]);
      pm.push_back(0.5 * (mr[i] + mp[i]));
      ps.push_back(std::sqrt(0.5 * (sr[i] * sr[i] + sp[i] * sp[i]) + d * d));
    }
    out["pooled"] = {{"mean", pm}, {"std", ps}};
    scales.push_back({"pooled", ps});
  }
  std::vector<std::string> dists{"random"};
  if (trainer) dists.push_back("policy");
  for (const auto& [sname, scale] : scales)
    for (const auto& d : dists)
      table["norm_" + sname + "/states_" + d] = kept_signal(doubles(out[d]["std"]), scale, a.noise_std);
  out["kept_signal_r2"] = table;
  out["env_obs_std"] = current;

  // A markdown table on stdout: per dimension the statistics, then the
  // signal kept by the noisy view for each (normalisation, state distribution).
  std::printf("| dim | random mean | random std |%s", trainer ? " policy mean | policy std | pooled mean | pooled std |" : "");
  for (const auto& [k, v] : out["kept_signal_r2"].items()) std::printf(" r2 %s |", k.c_str());
  std::printf("\n| ---");
  const size_t cols = 2 + (trainer ? 4 : 0) + out["kept_signal_r2"].size();
  for (size_t c = 0; c < cols; ++c) std::printf(" | ---");
  std::printf(" |\n");
  for (size_t i = 0; i < n; ++i) {
    std::printf("| %zu | %.4g | %.4g |", i, out["random"]["mean"][i].get<double>(), out["random"]["std"][i].get<double>());
    if (trainer)
      std::printf(" %.4g | %.4g | %.4g | %.4g |", out["policy"]["mean"][i].get<double>(),
                  out["policy"]["std"][i].get<double>(), out["pooled"]["mean"][i].get<double>(),
                  out["pooled"]["std"][i].get<double>());
    for (const auto& [k, v] : out["kept_signal_r2"].items()) std::printf(" %.3f |", v[i].get<double>());
    std::printf("\n");
  }
  if (!a.out.empty()) write_json_atomic(a.out, out);
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return mvrl::run_main("mvrl_obs_stats", body, argc, argv); }
