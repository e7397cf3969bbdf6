// DDPG + HER: the replay buffer's hindsight relabelling, target averaging,
// learning on an easy goal task, and the parking trainers end to end.
#include <filesystem>
#include <fstream>

#include "algorithms/ddpg_her/ddpg_her_agent.h"
#include "algorithms/evaluation.h"
#include "algorithms/policy_learning.h"
#include "algorithms/rl_math.h"
#include "core/scalars.h"
#include "envs/registry.h"
#include "test_helpers.h"

using namespace mvrl;

namespace {

// An easy goal task: a point in the plane moved by 0.1 * action per step,
// to within 0.1 of a goal; sparse reward -1 / 0, as the HER paper's tasks.
class PointGoalEnv : public Env, public GoalEnv {
 public:
  PointGoalEnv() {
    spec_.id = "point-goal";
    spec_.observation_space = Space::box({6}, -2.0f, 2.0f);
    spec_.action_space = Space::box({2}, -1.0f, 1.0f);
    spec_.max_episode_steps = 20;
  }
  const EnvSpec& spec() const override { return spec_; }
  std::vector<double> state() const override { return {x_, y_, gx_, gy_}; }
  int64_t observation_dim() const override { return 2; }
  int64_t goal_dim() const override { return 2; }
  torch::Tensor compute_reward(const torch::Tensor& a, const torch::Tensor& d) const override {
    return -((a - d).norm(2, 1) > 0.1).to(torch::kFloat32);
  }
  torch::Tensor is_success(const torch::Tensor& a, const torch::Tensor& d) const override {
    return (a - d).norm(2, 1) <= 0.1;
  }
  bool last_step_success() const override { return success_; }

 protected:
  Vec do_reset() override {
    x_ = y_ = 0;
    do {
      gx_ = rng().uniform(-0.8, 0.8);
      gy_ = rng().uniform(-0.8, 0.8);
    } while (std::hypot(gx_, gy_) < 0.3);
    return obs();
  }
  StepResult do_step(const Vec& a) override {
    x_ = std::clamp(x_ + 0.1 * a[0], -1.0, 1.0);
    y_ = std::clamp(y_ + 0.1 * a[1], -1.0, 1.0);
    StepResult r;
    r.obs = obs();
    const bool success = std::hypot(x_ - gx_, y_ - gy_) <= 0.1;
    success_ = success;
    r.reward = success ? 0.0 : -1.0;
    r.terminated = success;
    r.info["is_success"] = success ? 1.0 : 0.0;
    return r;
  }
  nlohmann::json save_dynamics() const override { return state(); }
  void load_dynamics(const nlohmann::json& s) override {
    const auto v = s.get<std::vector<double>>();
    x_ = v[0], y_ = v[1], gx_ = v[2], gy_ = v[3];
  }

 private:
  Vec obs() const {
    const float x = static_cast<float>(x_), y = static_cast<float>(y_);
    return {x, y, x, y, static_cast<float>(gx_), static_cast<float>(gy_)};
  }
  EnvSpec spec_;
  double x_ = 0, y_ = 0, gx_ = 0, gy_ = 0;
  bool success_ = false;
};

EnvConfig point_env_config(int num_envs = 1) {
  static bool registered = false;
  if (!registered) {
    register_env("test_point_goal", [](ConfigReader&) -> std::unique_ptr<Env> { return std::make_unique<PointGoalEnv>(); });
    registered = true;
  }
  json j = {{"name", "test_point_goal"}, {"num_envs", num_envs}};
  ConfigReader r(j, "env");
  return read_env_config(r);
}

// Episode e of length T: achieved_next[t] = (e, t), the desired goal (100, 100).
HerEpisode episode(int e, int64_t T) {
  HerEpisode ep;
  ep.obs = torch::zeros({T, 3});
  ep.obs_next = torch::zeros({T, 3});
  ep.achieved = torch::zeros({T, 2});
  ep.achieved_next = torch::stack({torch::full({T}, static_cast<float>(e)), torch::arange(T).to(torch::kFloat32)}, 1);
  ep.goal = torch::full({T, 2}, 100.0f);
  ep.action = torch::zeros({T, 2});
  return ep;
}

std::string row_text(const ScalarRow& r) {
  char value[32];
  std::snprintf(value, sizeof value, "%.17g", r.value);
  return std::to_string(r.step) + "," + r.tag + "," + value;
}

}  // namespace

TEST_CASE("ddpg-her: HER relabelling: rewards from compute_reward, future goals from later in the same episode",
          "[ddpg_her]") {
  torch::manual_seed(0);
  PointGoalEnv env;
  HerReplayBuffer buf(100, 3, 2, 2);
  const int64_t lengths[] = {5, 3, 7};
  for (int e = 0; e < 3; ++e) buf.store_episode(episode(e, lengths[e]));
  REQUIRE(buf.size() == 15);
  for (const std::string strategy : {"future", "final", "episode"}) {
    INFO(strategy);
    const HerBatch b = buf.sample(4000, parse_choice("strategy", strategy, her_strategy_names()), 4, env);
    REQUIRE(b.reward.allclose(env.compute_reward(b.achieved_next, b.goal)));
    const double relabelled = b.relabelled.to(torch::kFloat32).mean().item<double>();
    REQUIRE(relabelled == Approx(0.8).margin(0.03));  // 1 - 1 / (1 + k)
    for (int64_t i = 0; i < 4000; ++i) {
      const int64_t t = b.index[i].item<int64_t>(), src = b.goal_source[i].item<int64_t>();
      if (!b.relabelled[i].item<bool>()) {
        REQUIRE(src == -1);
        REQUIRE(b.goal[i][0].item<float>() == 100.0f);
        continue;
      }
      const auto [start, end] = buf.episode_of(t);
      REQUIRE(buf.episode_of(src) == std::make_pair(start, end));  // the same episode
      if (strategy == "future") REQUIRE(src >= t);
      if (strategy == "final") REQUIRE(src == end - 1);
      // The goal is what that transition achieved: (episode, step within it).
      REQUIRE(b.goal[i][1].item<float>() == static_cast<float>(src - start));
      REQUIRE(b.goal[i][0].item<float>() == b.achieved_next[i][0].item<float>());
    }
    // Relabelled with a goal achieved at that very step: reward 0 (success).
    const auto same = b.goal_source == b.index;
    REQUIRE(same.any().item<bool>());
    REQUIRE((b.reward.masked_select(same) == 0).all().item<bool>());
  }
  const HerBatch none = buf.sample(100, HerStrategy::kNone, 4, env);
  REQUIRE_FALSE(none.relabelled.any().item<bool>());
}

TEST_CASE("ddpg-her: the ring buffer drops the oldest transitions and keeps episodes consistent", "[ddpg_her]") {
  torch::manual_seed(1);
  PointGoalEnv env;
  HerReplayBuffer buf(10, 3, 2, 2);
  for (int e = 0; e < 3; ++e) buf.store_episode(episode(e, 4));
  REQUIRE(buf.size() == 10);
  REQUIRE(buf.stored_total() == 12);
  const HerBatch b = buf.sample(2000, HerStrategy::kFuture, 4, env);
  REQUIRE(b.index.min().item<int64_t>() >= 2);
  const auto src = b.goal_source.masked_select(b.relabelled);
  const auto idx = b.index.masked_select(b.relabelled);
  REQUIRE((src >= idx).all().item<bool>());
  REQUIRE((src < 12).all().item<bool>());
  REQUIRE_THROWS_AS(buf.store_episode(episode(3, 11)), std::invalid_argument);
}

TEST_CASE("ddpg-her: Polyak averaging of target networks on known tensors", "[ddpg_her]") {
  Mlp target(MlpOptions(3, {4}, 2)), online(MlpOptions(3, {4}, 2));
  {
    torch::NoGradGuard g;
    for (auto& p : target->parameters()) p.fill_(2.0);
    for (auto& p : online->parameters()) p.fill_(-1.0);
  }
  polyak_update(*target, *online, 0.95);
  for (const auto& p : target->parameters()) REQUIRE(p.allclose(torch::full_like(p, 0.95 * 2.0 + 0.05 * -1.0)));
  polyak_update(*target, *online, 0.95);
  for (const auto& p : target->parameters())
    REQUIRE(p.allclose(torch::full_like(p, 0.95 * (0.95 * 2.0 - 0.05) - 0.05)));
}

TEST_CASE("ddpg-her: a short run on an easy goal task improves the test success rate", "[ddpg_her]") {
  torch::manual_seed(3);
  const EnvConfig cfg = point_env_config();
  DdpgHerConfig c;
  c.hidden = {64, 64};
  c.batch_size = 128;
  c.batches = 20;
  c.cycles = 10;
  auto vec = std::make_unique<VecEnv>([&] { return make_multi_view_env(cfg); }, 2, 1);
  auto adapter = ObservationAdapter::single(observation_part_spaces(vec->view_spaces(), 2), 0);
  DdpgHerAgent agent(c, adapter, std::make_shared<PointGoalEnv>(), std::move(vec), 4000, "train/", 7);
  const std::string dir = mvrl_test::temp_dir("ddpg_her_smoke");
  ScalarWriter log(dir + "/scalars.csv");
  const double before = evaluate(agent.policy(), cfg, ViewSchedule::fixed(0), 50, 99, 5).success_rate();
  int64_t steps = 0;
  while (steps < 4000) steps += agent.iterate(log, steps);
  const EvalResult after = evaluate(agent.policy(), cfg, ViewSchedule::fixed(0), 50, 99, 5);
  INFO("success before " << before << ", after " << after.success_rate());
  REQUIRE(after.successes.size() == 50);
  REQUIRE(after.success_rate() >= before + 0.3);
}

TEST_CASE("ddpg-her: with a replay encoding the buffer keeps raw rows and each sampled batch is encoded anew",
          "[ddpg_her]") {
  torch::manual_seed(5);
  const EnvConfig cfg = point_env_config();
  DdpgHerConfig c;
  c.hidden = {16};
  c.batch_size = 8;
  c.batches = 1;
  c.cycles = 1;
  c.steps_per_cycle = 5;
  auto vec = std::make_unique<VecEnv>([&] { return make_multi_view_env(cfg); }, 1, 1);
  const auto parts = observation_part_spaces(vec->view_spaces(), 2);
  // A stand-in encoder that changes between updates: (x, y) -> scale * (x, y, x + y).
  double scale = 1.0;
  std::vector<int64_t> encoded;  // rows per encode() call
  auto encode = [&](const torch::Tensor& rows) {
    encoded.push_back(rows.size(0));
    return torch::cat({rows, rows.sum(1, true)}, 1) * scale;
  };
  auto adapter = ObservationAdapter::function(
      [&](const VecObs& obs) { return encode(obs.views[0].narrow(1, 0, 2)); }, 3);
  DdpgHerAgent agent(c, adapter, std::make_shared<PointGoalEnv>(), std::move(vec), 100, "train/", 1,
                     ReplayEncoding{ObservationAdapter::single(parts, 0), encode});
  std::vector<HerEpisode> seen;
  agent.set_episode_observer([&](const HerEpisode& e) { seen.push_back(e); });
  const std::string dir = mvrl_test::temp_dir("ddpg_her_replay_encoding");
  ScalarWriter log(dir + "/scalars.csv");
  for (int k = 0; k < 8; ++k) agent.iterate(log, 5 * k);
  REQUIRE(agent.buffer().obs_dim() == 2);  // the raw observation part, not the 3 encoded features
  REQUIRE_FALSE(seen.empty());
  int64_t stored = 0;
  for (const HerEpisode& e : seen) {
    stored += e.obs.size(0);
    REQUIRE(e.obs.size(1) == 2);
    // Raw positions: every next row is the following row (moves of at most 0.1 per step).
    REQUIRE(e.obs.slice(0, 1).equal(e.obs_next.slice(0, 0, -1)));
    REQUIRE((e.obs_next - e.obs).abs().max().item<float>() <= 0.1f + 1e-6f);
  }
  REQUIRE(stored == agent.buffer().size());
  // An update encodes the sampled rows and the next rows with the encoder as it is now.
  encoded.clear();
  scale = 3.0;
  agent.update();
  REQUIRE(encoded == std::vector<int64_t>{8, 8});
  // The rows sampled from the buffer are what the env gave, whatever the encoder does.
  PointGoalEnv env;
  const HerBatch b = agent.buffer().sample(16, HerStrategy::kNone, 0, env);
  REQUIRE(b.obs.size(1) == 2);
  REQUIRE(b.obs.abs().max().item<float>() <= 1.0f);
}

TEST_CASE("ddpg-her: parking runs log success per view, resume exactly, and refuse non-goal envs", "[ddpg_her]") {
  const std::string dir = mvrl_test::temp_dir("ddpg_her_parking");
  json c = {{"name", "parking_test"},
            {"seeds", {0}},
            {"threads", 1},
            {"env",
             {{"name", "parking"},
              {"options", {{"layout", "2019"}, {"max_episode_steps", 25}}},
              {"views", {{{"name", "original"}, {"type", "identity"}}, {{"name", "noisy"}, {"type", "paper_noisy"}}}}}},
            {"methods", {"ddpg-her", "mv-mf-ddpg-her", "mv-pt-ddpg-her"}},
            {"ddpg-her", {{"hidden", {16}}, {"batch_size", 16}, {"batches", 2}, {"cycles", 1}}},
            {"mv-mf-ddpg-her", {{"hidden", {16}}, {"batch_size", 16}, {"batches", 2}, {"cycles", 1}}},
            // MV-PT: 2 random rollouts of 25 steps (counted), the model on the observation parts.
            {"mv-pt-ddpg-her",
             {{"random_rollouts", 2},
              {"pretrain_iterations", 2},
              {"model_iterations", 1},
              {"model_every", 100},  // refits on the agent's data every other cycle of 2 x 25 steps
              {"model", {{"latent_dim", 4}, {"hidden", {16}}, {"learner", {{"length", 4}, {"batch", 4}}}}},
              {"ddpg-her", {{"hidden", {16}}, {"batch_size", 16}, {"batches", 2}, {"cycles", 1}}}}},
            {"total_interactions", 400},
            {"checkpoint_every", 100},
            {"eval", {{"every", 100}, {"episodes", 2}, {"num_envs", 2}}},
            {"plot", false}};
  std::ofstream(dir + "/config.json") << c.dump(2);
  ExperimentArgs a;
  a.config_file = dir + "/config.json";
  a.out = dir + "/full";
  REQUIRE(run_policy_learning(a) == 0);
  for (const std::string m : {"ddpg-her", "mv-mf-ddpg-her", "mv-pt-ddpg-her"}) {
    INFO(m);
    const std::string run = dir + "/full/" + m + "/seed_0";
    std::set<std::string> tags;
    std::vector<std::string> expected;
    const auto before = read_scalars(run + "/scalars.csv");
    for (const auto& r : before) {
      tags.insert(r.tag);
      expected.push_back(row_text(r));
    }
    for (const char* t : {"eval/success/original", "eval/success/noisy", "eval/success/mean", "eval/return/mean"})
      REQUIRE(tags.count(t) == 1);
    const json summary = load_json_file(run + "/summary.json");
    REQUIRE(summary["final_eval_success"].contains("mean"));
    if (m == "mv-pt-ddpg-her") REQUIRE(summary["timing"]["random_interactions"] == 50);  // 2 episodes of 25, counted
    // Each view's count: per-view agents, their own interactions; MV-MF sees every view every step.
    if (m == "ddpg-her") REQUIRE(summary["view_interactions"] == json::array({200, 200}));
    if (m == "mv-mf-ddpg-her") REQUIRE(summary["view_interactions"] == json::array({400, 400}));
    // Resume from the checkpoint at 300 interactions (the last two are kept): the same log.
    std::filesystem::remove(run + "/summary.json");
    std::filesystem::remove(run + "/checkpoints/ckpt_400.pt");
    REQUIRE(std::filesystem::exists(run + "/checkpoints/ckpt_300.pt"));
    ExperimentArgs resume;
    resume.resume = dir + "/full";
    REQUIRE(run_policy_learning(resume) == 0);
    const auto after = read_scalars(run + "/scalars.csv");
    std::vector<std::string> got;
    for (const auto& r : after) got.push_back(row_text(r));
    REQUIRE(got == expected);  // every value as written (9 significant digits), MV-PT's model losses included
  }
  json bad = c;
  bad["env"] = {{"name", "cartpole"}};
  bad["methods"] = {"ddpg-her"};
  bad.erase("mv-mf-ddpg-her");
  bad.erase("mv-pt-ddpg-her");
  std::ofstream(dir + "/bad.json") << bad.dump(2);
  a.config_file = dir + "/bad.json";
  a.out = dir + "/bad";
  MVRL_REQUIRE_THROWS_CONTAINING(run_policy_learning(a), "goal-conditioned");
}
