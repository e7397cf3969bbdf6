// What docs/architecture.md promises a newcomer: a new env, a new view and
// a new method are each one class and one registration line, made here
// from outside the libraries, and an experiment config can then use all
// three with evaluation, logging and checkpoints as for the built-in ones.
#include <catch2/catch.hpp>

#include <fstream>

#include "algorithms/policy_learning.h"
#include "algorithms/trainer.h"
#include "core/cli.h"
#include "core/config.h"
#include "envs/registry.h"
#include "test_helpers.h"

using namespace mvrl;

namespace {

// A corridor of positions -3..3: step left (0) or right (1); reaching +3
// pays 1 and ends the episode, and each step costs 0.1.
class Corridor : public Env {
 public:
  Corridor() {
    spec_.id = "corridor-v0";
    spec_.observation_space = Space::box({1}, -3.0f, 3.0f);
    spec_.action_space = Space::discrete(2);
    spec_.max_episode_steps = 20;
    spec_.reward_threshold = 0.5;
  }
  const EnvSpec& spec() const override { return spec_; }
  std::vector<double> state() const override { return {static_cast<double>(x_)}; }

 protected:
  Vec do_reset() override {
    x_ = 0;
    return {0.0f};
  }
  StepResult do_step(const Vec& action) override {
    x_ = std::max(-3, std::min(3, x_ + (action[0] > 0.5f ? 1 : -1)));
    StepResult r;
    r.obs = {static_cast<float>(x_)};
    r.terminated = x_ == 3;
    r.reward = r.terminated ? 1.0 : -0.1;
    return r;
  }

 private:
  EnvSpec spec_;
  int x_ = 0;
};

// A view that mirrors the corridor: the agent must learn that left is right.
class MirrorView : public View {
 public:
  std::string type() const override { return "mirror_1d"; }
  Space bind(const Space& in, const EnvSpec&) override { return in; }
  Vec observe(const Vec& x, Rng&) override { return {-x[0]}; }
  std::unique_ptr<View> clone() const override { return std::make_unique<MirrorView>(*this); }
};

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
