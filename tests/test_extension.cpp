// What docs/architecture.md promises a newcomer: a new env, a new view and
// a new method are each one class and one registration line, made here
// from outside the libraries, and an experiment config can then use all
// three with evaluation, logging and checkpoints as for the built-in ones.
#include <catch2/catch.hpp>

#include <sys/wait.h>

#include <cstdlib>
#include <fstream>

#include "algorithms/policy_learning.h"
#include "algorithms/trainer.h"
#include "core/cli.h"
#include "core/config.h"
#include "envs/registry.h"
#include "run_compare.h"
#include "test_helpers.h"
#include "../examples/downstream/corridor.h"  // the env and view a downstream project writes

using namespace mvrl;
using corridor::Corridor;
using corridor::MirrorView;

namespace {

// A method that has nothing to learn: it steps right while what it observes
// is >= 0, which solves the plain view and oscillates in the mirrored one.
class UphillPolicy : public Policy {
 public:
  torch::Tensor act(const VecObs& obs, bool) override {
    const int64_t n = obs.active.size(0);
    torch::Tensor a = torch::zeros({n}, torch::kInt64);
    for (int64_t i = 0; i < n; ++i) {
      const int64_t view = std::max<int64_t>(0, obs.active[i].item<int64_t>());
      a[i] = obs.views[static_cast<size_t>(view)][i][0].item<float>() >= 0 ? 1 : 0;
    }
    return a;
  }
};

class UphillTrainer : public Trainer {
 public:
  int64_t interactions() const override { return interactions_; }
  void train_until(int64_t target, ScalarWriter&) override { interactions_ = std::max(interactions_ + 10, target); }
  Policy& policy_for_view(int) override { return policy_; }
  void save(CheckpointWriter& ckpt) override { ckpt.add_counter("interactions", interactions_); }
  void load(CheckpointReader& ckpt) override { interactions_ = ckpt.counter("interactions"); }

 private:
  UphillPolicy policy_;
  int64_t interactions_ = 0;
};

}  // namespace

TEST_CASE("extension: a new env, view and method are one class and one registration each", "[extension]") {
  register_env("corridor", [](ConfigReader&) { return std::make_unique<Corridor>(); });
  register_view("mirror_1d", [](ConfigReader&) { return std::make_unique<MirrorView>(); });
  register_trainer("uphill", [](ConfigReader& section, const TrainerContext&) {
    section.finish();
    return std::make_unique<UphillTrainer>();
  });

  const std::string dir = mvrl_test::temp_dir("extension");
  const json config = {{"name", "corridor_test"},
                       {"threads", 1},
                       {"env",
                        {{"name", "corridor"},
                         {"views", {{{"name", "plain"}, {"type", "identity"}}, {{"name", "mirrored"}, {"type", "mirror_1d"}}}}}},
                       {"methods", {"uphill"}},
                       {"total_interactions", 30},
                       {"eval", {{"every", 10}, {"episodes", 2}, {"num_envs", 1}}},
                       {"plot", false}};
  std::ofstream(dir + "/config.json") << config.dump(2);
  ExperimentArgs args;
  args.config_file = dir + "/config.json";
  args.out = dir + "/run";
  REQUIRE(run_policy_learning(args) == 0);
  const json summary = load_json_file(dir + "/run/uphill/seed_0/summary.json");
  // Three steps right in the plain view: 1 - 2 x 0.1; the mirrored view steps right, left, ... for 20 steps.
  REQUIRE(summary["final_eval_return"]["plain"].get<double>() == Approx(0.8));
  REQUIRE(summary["final_eval_return"]["mirrored"].get<double>() == Approx(-2.0));
  REQUIRE(summary["threshold_per_view"].contains("plain"));
  REQUIRE_FALSE(summary["threshold_per_view"].contains("mirrored"));
  REQUIRE(std::ifstream(dir + "/run/uphill/seed_0/checkpoints/ckpt_30.pt").good());
}

TEST_CASE("extension: an env declares its command-line shorthands and named views, and mvrl_env reads them",
          "[extension][envs]") {
  const auto flags = env_flags("hopper");
  REQUIRE(flags.size() == 1);
  CHECK(flags[0].flag == "--init-joints");
  CHECK(flags[0].option == "init_joints");
  CHECK(env_flags("cartpole").empty());
  json options = json::object();
  apply_env_flag(options, flags[0], "0.1,-0.2,0");
  CHECK(options == json{{"init_joints", {0.1, -0.2, 0.0}}});
  CHECK_NOTHROW(make_env("hopper", options));
  MVRL_REQUIRE_THROWS_CONTAINING(apply_env_flag(options, flags[0], "1,nan,2"), "--init-joints: \"nan\" is not a number");
  MVRL_REQUIRE_THROWS_CONTAINING(apply_env_flag(options, flags[0], "1,2"), "--init-joints: expected 3 comma-separated");
  MVRL_REQUIRE_THROWS_CONTAINING(register_env("bad_flag", EnvRegistration{[](ConfigReader&) { return std::make_unique<Corridor>(); },
                                                                           {{"init", "x", 1, ""}}}),
                                 "needs a --name");

  // Named views: the paper's vector views by default, Pong's five image views.
  const json vector_views = named_views("cartpole", {});
  REQUIRE(vector_views.size() == 2);
  CHECK(vector_views[0] == json{{"name", "original"}, {"type", "identity"}});
  CHECK(vector_views[1] == json{{"name", "noisy"}, {"type", "paper_noisy"}});
  CHECK(named_views("cartpole", {"all"}) == vector_views);
  CHECK(named_views("pong", {}).size() == 5);
  CHECK(named_views("pong", {"mirror"}).size() == 1);
  MVRL_REQUIRE_THROWS_CONTAINING(named_views("cartpole", {"mirror"}), "unknown view \"mirror\" (known: original, noisy, or all alone)");

  // mvrl_env: RACECAR's --ball is options.ball, and an env that does not declare it refuses it by name.
  const std::string dir = mvrl_test::temp_dir("env_flags");
  const std::string exe = std::string(MVRL_BIN_DIR) + "/mvrl_env rollout --seed 3 --steps 3 ";
  auto run = [&](const std::string& args, const std::string& out) {
    const int rc = std::system((exe + args + " --out " + dir + "/" + out + " > " + dir + "/" + out + ".log 2>&1").c_str());
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  };
  REQUIRE(run("--ball 3,-4 --env racecar", "flag.csv") == 0);
  REQUIRE(run("--env racecar --option ball=[3,-4]", "option.csv") == 0);
  REQUIRE(run("--env racecar", "default.csv") == 0);
  const std::string flag = mvrl_test::read_text(dir + "/flag.csv");
  CHECK(flag == mvrl_test::read_text(dir + "/option.csv"));
  CHECK(flag != mvrl_test::read_text(dir + "/default.csv"));
  CHECK(run("--env cartpole --ball 3,-4", "refused.csv") == 2);
  CHECK(mvrl_test::read_text(dir + "/refused.csv.log")
            .find("unknown option --ball (env \"cartpole\" declares no flags of its own") != std::string::npos);
  CHECK(run("--env racecar --ball 3", "short.csv") == 2);
  // A flag no env declares is refused at once, without taking the next argument as its value.
  CHECK(run("--env cartpole --verbose --steps 5", "verbose.csv") == 2);
  CHECK(mvrl_test::read_text(dir + "/verbose.csv.log").find("unknown option --verbose (see --help)") != std::string::npos);
  CHECK(mvrl_test::read_text(dir + "/short.csv.log").find("--ball: expected 2 comma-separated numbers") != std::string::npos);
}
