// The policy-learning experiment end to end, in-process, on a tiny config.
#include <filesystem>
#include <set>

#include "algorithms/gradient_step.h"
#include "algorithms/policy_learning.h"
#include "algorithms/trainer.h"
#include "core/config.h"
#include "core/run_dir.h"
#include "core/scalars.h"
#include "core/signals.h"
#include "run_compare.h"
#include "test_helpers.h"

using namespace mvrl;
using mvrl_test::rows_without_wall_time;
using mvrl_test::summary_without_timing;

namespace {

std::string write_config(const std::string& dir, json overrides = json::object()) {
  json c = {{"name", "tiny"},
            {"seeds", {0, 1}},
            {"threads", 1},
            {"env",
             {{"name", "cartpole"},
              {"views", {{{"name", "original"}, {"type", "identity"}}, {{"name", "noisy"}, {"type", "paper_noisy"}}}},
              {"num_envs", 4}}},
            {"methods", {"random"}},
            {"total_interactions", 400},
            {"eval", {{"every", 200}, {"episodes", 3}, {"num_envs", 2}}},
            {"plot", false}};
  c.merge_patch(overrides);
  const std::string f = dir + "/config.json";
  std::ofstream(f) << c.dump(2);
  return f;
}


ExperimentArgs args_for(const std::string& config, const std::string& out) {
  ExperimentArgs a;
  a.config_file = config;
  a.out = out;
  return a;
}

ExperimentArgs resume_args(const std::string& run) {
  ExperimentArgs a;
  a.resume = run;
  return a;
}

std::string read_file(const std::string& f) {
  std::ifstream in(f, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}


// Test methods around "random": "random-stop" asks the run to stop (as a
// signal would) once seed `g_stop.seed` reaches `g_stop.at` interactions, in
// training or, with `in_eval`, a few steps into the next evaluation;
// "random-nan" fails like a diverged loss at `g_nan_at` interactions of seed 1.
struct StopPlan {
  int64_t seed = -1, at = -1;
  bool in_eval = false;
} g_stop;
int64_t g_nan_at = -1;

class StopPolicy : public Policy {
 public:
  StopPolicy(Policy& inner, std::function<void()> on_act) : inner_(inner), on_act_(std::move(on_act)) {}
  torch::Tensor act(const VecObs& obs, bool deterministic) override {
    on_act_();
    return inner_.act(obs, deterministic);
  }
  void episode_start(const torch::Tensor& starts) override { inner_.episode_start(starts); }

 private:
  Policy& inner_;
  std::function<void()> on_act_;
};

class WrappedRandom : public Trainer {
 public:
  WrappedRandom(ConfigReader& section, const TrainerContext& ctx, bool nan)
      : inner_(make_trainer("random", section, ctx)), seed_(static_cast<int64_t>(ctx.seed)), nan_(nan),
        policy_(inner_->policy_for_view(0), [this] {
          if (!nan_ && g_stop.in_eval && g_stop.seed == seed_ && inner_->interactions() >= g_stop.at && ++eval_acts_ == 3)
            request_stop();
        }) {}
  int64_t interactions() const override { return inner_->interactions(); }
  void train_until(int64_t target, ScalarWriter& log) override {
    inner_->train_until(target, log);
    const bool due = inner_->interactions() >= (nan_ ? g_nan_at : g_stop.at);
    if (nan_ && seed_ == 1 && g_nan_at >= 0 && due) throw NonFiniteLoss("non-finite loss (nan): test");
    if (!nan_ && !g_stop.in_eval && g_stop.seed == seed_ && g_stop.at >= 0 && due && !stopped_) {
      stopped_ = true;
      request_stop();
    }
  }
  Policy& policy_for_view(int) override { return policy_; }
  void save(CheckpointWriter& ckpt) override { inner_->save(ckpt); }
  void load(CheckpointReader& ckpt) override { inner_->load(ckpt); }

 private:
  std::unique_ptr<Trainer> inner_;
  int64_t seed_;
  bool nan_, stopped_ = false;
  int eval_acts_ = 0;
  StopPolicy policy_;
};

void register_test_methods() {
  register_trainer("random-stop", [](ConfigReader& s, const TrainerContext& c) -> std::unique_ptr<Trainer> {
    return std::make_unique<WrappedRandom>(s, c, false);
  });
  register_trainer("random-nan", [](ConfigReader& s, const TrainerContext& c) -> std::unique_ptr<Trainer> {
    return std::make_unique<WrappedRandom>(s, c, true);
  });
}

// Runs `args`; a stop plan is reset afterwards, as is the stop flag.
int run_with(const ExperimentArgs& args, StopPlan plan = {}) {
  g_stop = plan;
  const int rc = run_policy_learning(args);
  g_stop = {};
  clear_stop_request();
  return rc;
}

}  // namespace

TEST_CASE("experiment: writes the run layout and is reproducible under a seed", "[experiment]") {
  const std::string dir = mvrl_test::temp_dir("experiment");
  const std::string cfg = write_config(dir);
  REQUIRE(run_policy_learning(args_for(cfg, dir + "/run1")) == 0);
  REQUIRE(run_policy_learning(args_for(cfg, dir + "/run2")) == 0);
  for (const char* f : {"config.json", "summary.json", "random/seed_0/config.json", "random/seed_0/scalars.csv",
                        "random/seed_0/summary.json", "random/seed_1/scalars.csv"})
    REQUIRE(std::filesystem::exists(dir + "/run1/" + f));
  REQUIRE_FALSE(std::filesystem::is_empty(dir + "/run1/random/seed_0/checkpoints"));
  const auto a = rows_without_wall_time(dir + "/run1/random/seed_0/scalars.csv");
  const auto b = rows_without_wall_time(dir + "/run2/random/seed_0/scalars.csv");
  REQUIRE(a.size() > 6);
  REQUIRE(a == b);
  REQUIRE(a != rows_without_wall_time(dir + "/run1/random/seed_1/scalars.csv"));
  // The saved config is the resolved one: defaults filled in, seed narrowed.
  const json saved = load_json_file(dir + "/run1/random/seed_0/config.json");
  REQUIRE(saved["seed"] == 0);
  REQUIRE(saved["device"] == "cpu");
  REQUIRE(saved["env"]["views"][1]["noise_std"] == 0.1);
  const json summary = load_json_file(dir + "/run1/summary.json");
  REQUIRE(summary["methods"]["random"]["per_seed"].size() == 2);
  // Random cartpole lasts about 22 steps; its test return is nowhere near 195.
  const double mean = summary["methods"]["random"]["final_eval_return_mean"];
  REQUIRE(mean > 8);
  REQUIRE(mean < 60);
}

TEST_CASE("experiment: bad configs fail before any run with the JSON path", "[experiment]") {
  const std::string dir = mvrl_test::temp_dir("experiment_bad");
  MVRL_REQUIRE_THROWS_CONTAINING(run_policy_learning(args_for(write_config(dir, {{"total_interactions", -5}}), dir + "/r")),
                                 "total_interactions: expected an integer in [1, 1e+15], got -5");
  MVRL_REQUIRE_THROWS_CONTAINING(run_policy_learning(args_for(write_config(dir, {{"methods", {"ppo2"}}}), dir + "/r")),
                                 "methods[0]: expected an array of strings from");
  MVRL_REQUIRE_THROWS_CONTAINING(run_policy_learning(args_for(write_config(dir, {{"device", "cuda"}}), dir + "/r")),
                                 "requested, but this LibTorch build has no CUDA");
  MVRL_REQUIRE_THROWS_CONTAINING(run_policy_learning(args_for(write_config(dir, {{"random", {{"lr", 1}}}}), dir + "/r")),
                                 "random.lr: unknown key");
  MVRL_REQUIRE_THROWS_CONTAINING(run_policy_learning(args_for(write_config(dir, {{"env", {{"name", "carpole"}}}}), dir + "/r")),
                                 "env.name: expected one of \"cartpole\"");
  REQUIRE_FALSE(std::filesystem::exists(dir + "/r/random"));
}

TEST_CASE("experiment: a run stopped mid-way and resumed equals an uninterrupted one, row for row", "[experiment]") {
  register_test_methods();
  const std::string dir = mvrl_test::temp_dir("experiment_resume");
  // 3 envs: iterations of 3 interactions overshoot every evaluation step.
  const std::string cfg = write_config(dir, {{"methods", {"random-stop"}},
                                             {"checkpoint_every", 60},
                                             {"env", {{"num_envs", 3}}}});
  REQUIRE(run_with(args_for(cfg, dir + "/full")) == 0);

  // Stops in training (seed 0, at 250 interactions), then in seed 1's
  // evaluation after 300; each resume continues from the last checkpoint.
  REQUIRE(run_with(args_for(cfg, dir + "/cut"), {0, 250, false}) == 130);
  REQUIRE_FALSE(std::filesystem::exists(dir + "/cut/random-stop/seed_0/summary.json"));
  REQUIRE_FALSE(std::filesystem::exists(dir + "/cut/random-stop/seed_1"));
  REQUIRE(run_with(resume_args(dir + "/cut"), {1, 300, true}) == 130);
  REQUIRE(std::filesystem::exists(dir + "/cut/random-stop/seed_0/summary.json"));
  REQUIRE_FALSE(std::filesystem::exists(dir + "/cut/random-stop/seed_1/summary.json"));
  // The finished seed is skipped: its files stay byte for byte (wall times included).
  const std::string seed0_rows = read_file(dir + "/cut/random-stop/seed_0/scalars.csv");
  const std::string seed0_summary = read_file(dir + "/cut/random-stop/seed_0/summary.json");
  REQUIRE(run_with(resume_args(dir + "/cut")) == 0);
  REQUIRE(read_file(dir + "/cut/random-stop/seed_0/scalars.csv") == seed0_rows);
  REQUIRE(read_file(dir + "/cut/random-stop/seed_0/summary.json") == seed0_summary);

  for (const char* seed : {"seed_0", "seed_1"}) {
    CAPTURE(seed);
    const std::string a = dir + "/full/random-stop/" + seed, b = dir + "/cut/random-stop/" + seed;
    const auto full = rows_without_wall_time(a + "/scalars.csv");
    REQUIRE(full.size() > 30);
    REQUIRE(rows_without_wall_time(b + "/scalars.csv") == full);
    REQUIRE(summary_without_timing(b + "/summary.json") == summary_without_timing(a + "/summary.json"));
  }
  REQUIRE(load_json_file(dir + "/cut/summary.json")["methods"] == load_json_file(dir + "/full/summary.json")["methods"]);
}

TEST_CASE("experiment: each evaluation runs and is logged once, also when an iteration overshoots", "[experiment]") {
  const std::string dir = mvrl_test::temp_dir("experiment_eval_once");
  // 4 envs, evaluations every 2 interactions: every iteration passes two evaluation steps.
  const std::string cfg =
      write_config(dir, {{"seeds", {0}}, {"total_interactions", 42}, {"eval", {{"every", 2}}}, {"env", {{"num_envs", 4}}}});
  REQUIRE(run_policy_learning(args_for(cfg, dir + "/r")) == 0);
  std::set<std::pair<int64_t, std::string>> seen;
  std::set<int64_t> steps;
  for (const auto& r : read_scalars(dir + "/r/random/seed_0/scalars.csv"))
    if (r.tag.rfind("eval/", 0) == 0) {
      REQUIRE(seen.insert({r.step, r.tag}).second);
      steps.insert(r.step);
    }
  // 0, then after every iteration of 4, and at the end (44: the last iteration overshoots 42).
  std::set<int64_t> expected;
  for (int64_t s = 0; s <= 44; s += 4) expected.insert(s);
  REQUIRE(steps == expected);
}

TEST_CASE("experiment: resume falls back past an unreadable newest checkpoint and still matches", "[experiment]") {
  register_test_methods();
  const std::string dir = mvrl_test::temp_dir("experiment_fallback");
  const std::string cfg = write_config(dir, {{"seeds", {0}}, {"methods", {"random-stop"}}, {"checkpoint_every", 40}});
  REQUIRE(run_with(args_for(cfg, dir + "/full")) == 0);
  REQUIRE(run_with(args_for(cfg, dir + "/cut"), {0, 330, false}) == 130);
  const std::string ck = dir + "/cut/random-stop/seed_0/checkpoints";
  const std::string newest = latest_checkpoint(ck);
  REQUIRE(!newest.empty());
  {
    std::fstream f(newest, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(200);
    f.put('\x7f');
  }
  std::ofstream(ck + "/ckpt_best.pt") << "a user's copy";
  std::ofstream(ck + "/ckpt_999.pt.tmp.4242") << "half a checkpoint";
  REQUIRE(run_with(resume_args(dir + "/cut")) == 0);
  REQUIRE(rows_without_wall_time(dir + "/cut/random-stop/seed_0/scalars.csv") ==
          rows_without_wall_time(dir + "/full/random-stop/seed_0/scalars.csv"));
  REQUIRE(std::filesystem::exists(ck + "/ckpt_best.pt"));
  REQUIRE_FALSE(std::filesystem::exists(ck + "/ckpt_999.pt.tmp.4242"));
}

TEST_CASE("experiment: a non-finite loss stops its seed only, and the run exits non-zero", "[experiment]") {
  register_test_methods();
  const std::string dir = mvrl_test::temp_dir("experiment_nan");
  g_nan_at = 250;
  const std::string cfg = write_config(dir, {{"methods", {"random-nan", "random"}}, {"checkpoint_every", 100}});
  const int rc = run_policy_learning(args_for(cfg, dir + "/r"));
  g_nan_at = -1;
  REQUIRE(rc == 3);
  const json failed = load_json_file(dir + "/r/random-nan/seed_1/summary.json");
  REQUIRE(failed["status"] == "failed");
  REQUIRE(failed["failed_at_interactions"].get<int64_t>() >= 250);
  REQUIRE(std::filesystem::exists(failed["last_checkpoint"].get<std::string>()));
  REQUIRE(failed["last_checkpoint"].get<std::string>().find("ckpt_200.pt") != std::string::npos);
  REQUIRE(load_json_file(dir + "/r/random-nan/seed_0/summary.json")["status"] == "done");
  REQUIRE(load_json_file(dir + "/r/random/seed_1/summary.json")["status"] == "done");
  const json top = load_json_file(dir + "/r/summary.json");
  REQUIRE(top["methods"]["random-nan"]["failed_seeds"][0]["seed"] == 1);
  REQUIRE(top["methods"]["random-nan"]["per_seed"].size() == 1);
  REQUIRE(top["methods"]["random"]["per_seed"].size() == 2);
}

TEST_CASE("experiment: run directories are never mixed: non-empty needs --overwrite, a lock refuses a second run",
          "[experiment]") {
  const std::string dir = mvrl_test::temp_dir("experiment_dirs");
  const std::string cfg = write_config(dir, {{"seeds", {0}}, {"total_interactions", 40}, {"eval", {{"every", 20}}}});
  REQUIRE(run_policy_learning(args_for(cfg, dir + "/r")) == 0);
  MVRL_REQUIRE_THROWS_CONTAINING(run_policy_learning(args_for(cfg, dir + "/r")),
                                 "run directory is not empty (it holds ");
  ExperimentArgs again = args_for(cfg, dir + "/r");
  again.overwrite = true;
  std::ofstream(dir + "/r/random/stale.txt") << "from the old run";
  REQUIRE(run_policy_learning(again) == 0);
  REQUIRE_FALSE(std::filesystem::exists(dir + "/r/random/stale.txt"));
  // --overwrite empties only what looks like a run directory.
  std::filesystem::create_directories(dir + "/other");
  std::ofstream(dir + "/other/thesis.tex") << "precious";
  ExperimentArgs other = args_for(cfg, dir + "/other");
  other.overwrite = true;
  MVRL_REQUIRE_THROWS_CONTAINING(run_policy_learning(other), "has no config.json");
  REQUIRE(std::filesystem::exists(dir + "/other/thesis.tex"));
  {
    RunDirLock held(dir + "/r");
    MVRL_REQUIRE_THROWS_CONTAINING(run_policy_learning(resume_args(dir + "/r")), "in use by another process");
    MVRL_REQUIRE_THROWS_CONTAINING(RunDirLock(dir + "/r"), "in use by another process");
  }
  REQUIRE(run_policy_learning(resume_args(dir + "/r")) == 0);  // finished seeds only: nothing to do
}

TEST_CASE("experiment: --set methods picks methods of a comparison config, --check builds and runs nothing",
          "[experiment]") {
  const std::string dir = mvrl_test::temp_dir("experiment_methods");
  const std::string cfg = write_config(dir, {{"seeds", {0}},
                                             {"methods", {"random", "ppo"}},
                                             {"ppo", {{"horizon", 16}, {"num_envs", 4}}},
                                             {"total_interactions", 40},
                                             {"eval", {{"every", 20}}}});
  ExperimentArgs check = args_for(cfg, dir + "/checked");
  check.check = true;
  REQUIRE(run_policy_learning(check) == 0);
  REQUIRE_FALSE(std::filesystem::exists(dir + "/checked"));
  ExperimentArgs one = args_for(cfg, dir + "/r");
  one.overrides = {"methods=[\"random\"]"};
  REQUIRE(run_policy_learning(one) == 0);
  REQUIRE(std::filesystem::exists(dir + "/r/random/seed_0/summary.json"));
  REQUIRE_FALSE(std::filesystem::exists(dir + "/r/ppo"));
  REQUIRE_FALSE(load_json_file(dir + "/r/config.json").contains("ppo"));
}

TEST_CASE("experiment: env.num_envs that a method would ignore, and bad names and sizes, are config errors",
          "[experiment]") {
  const std::string dir = mvrl_test::temp_dir("experiment_num_envs");
  ExperimentArgs a = args_for(write_config(dir, {{"methods", {"ppo"}}, {"ppo", {{"num_envs", 2}}}}), dir + "/r");
  a.check = true;
  MVRL_REQUIRE_THROWS_CONTAINING(run_policy_learning(a), "env.num_envs: 4, but method ppo runs ppo.num_envs = 2 envs");
  a.config_file = write_config(dir, {{"methods", {"ppo"}}, {"ppo", {{"num_envs", 4}}}});
  REQUIRE(run_policy_learning(a) == 0);
  a.config_file = write_config(dir, {{"name", "../escape"}});
  MVRL_REQUIRE_THROWS_CONTAINING(run_policy_learning(a), "name: expected a directory name");
  a.config_file = write_config(dir, {{"total_interactions", 1e19}});
  MVRL_REQUIRE_THROWS_CONTAINING(run_policy_learning(a), "total_interactions: expected an integer");
  a.config_file = write_config(dir, {{"total_interactions", 9223372036854775807LL}});
  MVRL_REQUIRE_THROWS_CONTAINING(run_policy_learning(a), "total_interactions: expected an integer in [1, 1e+15]");
}
