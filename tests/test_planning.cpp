// The planners on hand-made dynamics with a known optimum, the rollout
// scoring rules (termination), the env task models, and MPC with the true
// Cartpole equations as the model.
#include <cmath>

#include "algorithms/planning/planner.h"
#include "envs/cartpole.h"
#include "envs/pendulum.h"
#include "envs/registry.h"
#include "envs/task_model.h"
#include "test_helpers.h"

using namespace mvrl;

namespace {

// A 1-D point: x' = x + a, observed directly.
class PointModel : public DynamicsModel {
 public:
  explicit PointModel(bool discrete) : discrete_(discrete) {}
  torch::Tensor step(const torch::Tensor& state, const torch::Tensor& action) override {
    // Discrete actions 0, 1, 2 move by -1, 0, +1.
    const torch::Tensor move = discrete_ ? (action - 1).to(torch::kFloat32).unsqueeze(1) : action;
    return state + move;
  }
  torch::Tensor observation(const torch::Tensor& state) override { return state; }

 private:
  bool discrete_;
};

TaskModel reach(double target) {
  TaskModel t;
  t.reward = [target](const torch::Tensor& obs, const torch::Tensor&) {
    return -(obs.select(1, 0) - target).pow(2);
  };
  return t;
}

std::unique_ptr<Planner> planner(const json& config, const Space& space) {
  ConfigReader r(config, "planner");
  return make_planner(r, space);
}

// The Cartpole equations of envs/cartpole.cpp, batched (the true simulator as
// a DynamicsModel: state = observation = (x, x_dot, theta, theta_dot)).
class TrueCartpole : public DynamicsModel {
 public:
  torch::Tensor step(const torch::Tensor& s, const torch::Tensor& action) override {
    using C = Cartpole;
    const torch::Tensor x = s.select(1, 0), xd = s.select(1, 1), th = s.select(1, 2), thd = s.select(1, 3);
    const torch::Tensor force = torch::where(action == 1, torch::full_like(x, C::kForceMag),
                                             torch::full_like(x, -C::kForceMag));
    const torch::Tensor cos_t = th.cos(), sin_t = th.sin();
    const torch::Tensor temp = (force + C::kPoleMassLength * thd * thd * sin_t) / C::kTotalMass;
    const torch::Tensor th_acc = (C::kGravity * sin_t - cos_t * temp) /
                                 (C::kHalfLength * (4.0 / 3.0 - C::kMassPole * cos_t * cos_t / C::kTotalMass));
    const torch::Tensor x_acc = temp - C::kPoleMassLength * th_acc * cos_t / C::kTotalMass;
    return torch::stack({x + C::kTau * xd, xd + C::kTau * x_acc, th + C::kTau * thd, thd + C::kTau * th_acc}, 1);
  }
  torch::Tensor observation(const torch::Tensor& s) override { return s; }
};

}  // namespace

TEST_CASE("planning: every planner finds the optimum of a discrete 1-D reach", "[planning]") {
  // From 0 to target 3 in 5 steps of -1/0/+1: +1, +1, +1, stay, stay, return -(4 + 1) = -5.
  // Random shooting must draw that one sequence of 243: 5000 draws miss it
  // with probability 1e-9 (1000 draws missed it 1.6% of the time, and did).
  torch::manual_seed(0);
  PointModel model(true);
  const Space space = Space::discrete(3);
  for (const json& cfg : {json{{"type", "random_shooting"}, {"horizon", 5}, {"population", 5000}},
                         json{{"type", "cem"}, {"horizon", 5}, {"population", 100}, {"iterations", 5}, {"elites", 10}},
                         json{{"type", "hill_climbing"}, {"horizon", 5}, {"population", 20}, {"iterations", 30},
                              {"mutation_prob", 0.3}}}) {
    INFO(cfg.dump());
    auto p = planner(cfg, space);
    const Plan plan = p->plan(model, torch::zeros({1}), reach(3.0));
    REQUIRE(plan.predicted_return == Approx(-5.0));
    REQUIRE(plan.actions.sizes().vec() == std::vector<int64_t>{5});
    REQUIRE(plan.actions.slice(0, 0, 3).eq(2).all().item<bool>());
  }
}

TEST_CASE("planning: CEM and hill climbing reach a continuous optimum, random shooting gets close", "[planning]") {
  // a in [-1, 1], target 2.5 in 5 steps: 1, 1, 0.5, 0, 0 with return -(1.5^2 + 0.5^2) = -2.5.
  torch::manual_seed(1);
  PointModel model(false);
  const Space space = Space::box({1}, -1.0f, 1.0f);
  struct Case {
    json cfg;
    double tol;
  };
  for (const Case& k :
       {Case{{{"type", "cem"}, {"horizon", 5}, {"population", 200}, {"iterations", 10}, {"elites", 20}}, 0.05},
        Case{{{"type", "hill_climbing"}, {"horizon", 5}, {"population", 50}, {"iterations", 60},
              {"mutation_std", 0.2}},
             0.05},
        Case{{{"type", "random_shooting"}, {"horizon", 5}, {"population", 20000}}, 1.0}}) {
    INFO(k.cfg.dump());
    auto p = planner(k.cfg, space);
    const Plan plan = p->plan(model, torch::zeros({1}), reach(2.5));
    REQUIRE(plan.actions.sizes().vec() == std::vector<int64_t>{5, 1});
    REQUIRE(plan.predicted_return == Approx(-2.5).margin(k.tol));
    REQUIRE(plan.predicted_return <= -2.5 + 1e-4);  // nothing beats the optimum
    REQUIRE(plan.actions[0][0].item<double>() > (k.tol < 0.5 ? 0.9 : 0.5));
    REQUIRE(plan.actions.abs().max().item<double>() <= 1.0);  // clipped to the box
  }
}

namespace {

// One step from 0: action 0 moves to +1 for sure; action 1 to N(-0.5, 5^2).
// The reward is where the point lands, so action 0 is better in expectation
// and action 1 in its luckiest single draws.
class GambleModel : public DynamicsModel {
 public:
  torch::Tensor step(const torch::Tensor& state, const torch::Tensor& action) override {
    const torch::Tensor gamble = (action == 1).to(torch::kFloat32).unsqueeze(1);
    const torch::Tensor noise = -0.5 + 5.0 * torch::randn_like(state);
    return state + (1 - gamble) * 1.0 + gamble * noise;
  }
  torch::Tensor observation(const torch::Tensor& state) override { return state; }
};

}  // namespace

TEST_CASE("planning: particles average a stochastic model's rollouts", "[planning]") {
  torch::manual_seed(0);
  GambleModel model;
  TaskModel land;
  land.reward = [](const torch::Tensor& obs, const torch::Tensor&) { return obs.select(1, 0); };
  const json one = {{"type", "random_shooting"}, {"horizon", 1}, {"population", 200}};
  json many = one;
  many["particles"] = 2000;
  // One draw per candidate: the best-looking candidate is a lucky gamble.
  const Plan lucky = planner(one, Space::discrete(2))->plan(model, torch::zeros({1}), land);
  REQUIRE(lucky.actions[0].item<int64_t>() == 1);
  REQUIRE(lucky.predicted_return > 1.0);
  // 2000 draws each: the expected returns, 1 and -0.5 +- 0.11.
  const Plan safe = planner(many, Space::discrete(2))->plan(model, torch::zeros({1}), land);
  REQUIRE(safe.actions[0].item<int64_t>() == 0);
  REQUIRE(safe.predicted_return == Approx(1.0));
}

TEST_CASE("planning: a sequence earns nothing after a predicted termination", "[planning]") {
  PointModel model(true);
  TaskModel t;
  t.reward = [](const torch::Tensor& obs, const torch::Tensor&) { return torch::ones({obs.size(0)}); };
  t.terminated = [](const torch::Tensor& obs) { return obs.select(1, 0) >= 2; };
  // Moving up: x = 1 earns 1, x = 2 terminates and still earns its reward (as
  // Gym counts the terminating step), x = 3 and 4 earn nothing.
  const torch::Tensor up = torch::full({1, 4}, 2, torch::kInt64), stay = torch::ones({1, 4}, torch::kInt64);
  const torch::Tensor r = rollout_returns(model, torch::zeros({1}), torch::cat({up, stay}), t);
  REQUIRE(r[0].item<double>() == Approx(2.0));
  REQUIRE(r[1].item<double>() == Approx(4.0));
  REQUIRE(rollout_returns(model, torch::zeros({1}), stay, t, 0.5)[0].item<double>() == Approx(1 + 0.5 + 0.25 + 0.125));
}

TEST_CASE("planning: task models of Cartpole and Pendulum", "[planning]") {
  const TaskModel c = make_task_model("cartpole");
  const torch::Tensor obs = torch::tensor({0.0f, 0.0f, 0.0f, 0.0f, 2.5f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, -0.3f, 0.0f})
                                .reshape({3, 4});
  REQUIRE(c.reward(obs, torch::zeros({3}, torch::kInt64)).equal(torch::tensor({1.0f, 0.0f, 0.0f})));
  REQUIRE(c.terminated(obs).equal(torch::tensor({false, true, true})));
  const TaskModel p = make_task_model("pendulum");
  const torch::Tensor up = torch::tensor({1.0f, 0.0f, 0.0f, -1.0f, 0.0f, 2.0f}).reshape({2, 3});
  const torch::Tensor r = p.reward(up, torch::tensor({0.0f, 3.0f}).reshape({2, 1}));
  REQUIRE(r[0].item<double>() == Approx(0.0));
  REQUIRE(r[1].item<double>() == Approx(-(M_PI * M_PI + 0.4 + 0.004)).epsilon(1e-5));  // torque clipped to 2
  REQUIRE_FALSE(static_cast<bool>(p.terminated));
  MVRL_REQUIRE_THROWS_CONTAINING(make_task_model("pong"), "no task model for env \"pong\"");
  MVRL_REQUIRE_THROWS_CONTAINING(c.reward(torch::zeros({2, 3}), torch::zeros({2})), "expected observations [P, 4]");
}

TEST_CASE("planning: the shaped Cartpole reward ranks states inside the thresholds", "[planning]") {
  const TaskModel c = make_task_model("cartpole", TaskReward::kShaped);
  // Centred; pole at half the threshold; cart at half its threshold; outside.
  const float half_theta = static_cast<float>(Cartpole::kThetaThreshold / 2), half_x = static_cast<float>(Cartpole::kXThreshold / 2);
  const torch::Tensor obs = torch::tensor({0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, half_theta, 0.0f, half_x, 0.0f, 0.0f, 0.0f,
                                           0.0f, 0.0f, -0.3f, 0.0f})
                                .reshape({4, 4});
  const torch::Tensor r = c.reward(obs, torch::zeros({4}, torch::kInt64));
  REQUIRE(r[0].item<double>() == Approx(1.0));
  REQUIRE(r[1].item<double>() == Approx(1.0 - 0.5 * 0.25));
  REQUIRE(r[2].item<double>() == Approx(1.0 - 0.25 * 0.25));
  REQUIRE(r[3].item<double>() == 0.0);
  REQUIRE(c.terminated(obs).equal(torch::tensor({false, false, false, true})));
  // Pendulum has no surrogate: "shaped" is its own reward.
  const torch::Tensor up = torch::tensor({-1.0f, 0.0f, 2.0f}).reshape({1, 3});
  REQUIRE(make_task_model("pendulum", TaskReward::kShaped).reward(up, torch::zeros({1, 1})).item<double>() ==
          Approx(make_task_model("pendulum").reward(up, torch::zeros({1, 1})).item<double>()));
  MVRL_REQUIRE_THROWS_CONTAINING(parse_choice("reward", "dense", task_reward_names()), "unknown reward \"dense\"");
  // A new env gives its task model in its registration: planning finds it
  // by the env's name, and an env registered without one is refused by name.
  register_env("corridor_planning_test",
               EnvRegistration([](ConfigReader&) -> std::unique_ptr<Env> { return std::make_unique<Pendulum>(); })
                   .with_task_model([](TaskReward) { return pendulum_task_model(); }));
  register_env("corridor_unplanned_test", [](ConfigReader&) -> std::unique_ptr<Env> { return std::make_unique<Pendulum>(); });
  const TaskModel added = make_task_model("corridor_planning_test");
  REQUIRE(added.reward(up, torch::zeros({1, 1})).item<double>() ==
          Approx(make_task_model("pendulum").reward(up, torch::zeros({1, 1})).item<double>()));
  try {
    make_task_model("corridor_unplanned_test");
    FAIL("an env without a task model was planned in");
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what(), head = "no task model for env \"corridor_unplanned_test\" (planning needs one; available: ";
    REQUIRE(m.find(head) == 0);
    const std::string available = m.substr(head.size());  // the envs with a task model, whatever else is registered
    for (const char* planned : {"cartpole", "corridor_planning_test", "pendulum"})
      CHECK(available.find(planned) != std::string::npos);
    for (const char* unplanned : {"corridor_unplanned_test", "parking", "hopper"})
      CHECK(available.find(unplanned) == std::string::npos);
  }
}

TEST_CASE("planning: MPC with each planner balances the true Cartpole", "[planning]") {
  torch::manual_seed(2);
  TrueCartpole model;
  const TaskModel task = cartpole_task_model();
  for (const json& cfg : {json{{"type", "random_shooting"}, {"horizon", 15}, {"population", 100}},
                         json{{"type", "cem"}, {"horizon", 15}, {"population", 50}, {"iterations", 3}, {"elites", 5}},
                         json{{"type", "hill_climbing"}, {"horizon", 15}, {"population", 20}, {"iterations", 10}, {"mutation_prob", 0.2}}}) {
    INFO(cfg.dump());
    auto p = planner(cfg, Space::discrete(2));
    Cartpole env;
    env.reset(3);
    p->reset();
    double ret = 0;
    for (int t = 0; t < 200; ++t) {
      const auto s = env.state();
      const torch::Tensor state = torch::tensor(std::vector<float>(s.begin(), s.end()));
      const Plan plan = p->plan(model, state, task);
      const auto r = env.step(Vec{static_cast<float>(plan.actions[0].item<int64_t>())});
      ret += r.reward;
      if (r.terminated || r.truncated) break;
    }
    REQUIRE(ret == 200.0);
  }
}

TEST_CASE("planning: config errors name the key", "[planning]") {
  MVRL_REQUIRE_THROWS_CONTAINING(planner(json{{"type", "cem"}, {"mutation_prob", 0.1}}, Space::discrete(2)),
                                 "planner.mutation_prob");
  MVRL_REQUIRE_THROWS_CONTAINING(planner(json{{"type", "cem"}, {"population", 10}, {"elites", 20}}, Space::discrete(2)),
                                 "planner.elites");
  MVRL_REQUIRE_THROWS_CONTAINING(planner(json{{"type", "gradient"}}, Space::discrete(2)), "planner.type");
}
