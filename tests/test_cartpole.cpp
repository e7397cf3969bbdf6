#include "envs/cartpole.h"
#include "test_helpers.h"

using mvrl::Cartpole;
using mvrl::CartpoleOptions;
using mvrl::Vec;

TEST_CASE("cartpole: steps match the Gym equations (golden values)", "[cartpole]") {
  // Expected states computed by hand from Gym's equations in double precision.
  Cartpole env;
  env.reset(0);
  env.set_state({0.01, -0.02, 0.03, 0.04});
  const int actions[] = {1, 0, 0, 1, 1};
  const double expected[5][4] = {
      {0.0096000000000000009, 0.17467919574755525, 0.030799999999999998, -0.24306871796000815},
      {0.013093583914951107, -0.020868848948191993, 0.025938625640799833, 0.059167999939416543},
      {0.012676206935987267, -0.21635292104612766, 0.027121985639588165, 0.35992057137841382},
      {0.0083491485150647138, -0.021626799199488206, 0.034320397067156443, 0.075911698947444095},
      {0.0079166125310749496, 0.17298676004769037, 0.035838631046105324, -0.20574851582677406}};
  for (int t = 0; t < 5; ++t) {
    auto r = env.step(Vec{static_cast<float>(actions[t])});
    const auto s = env.state();
    for (int k = 0; k < 4; ++k) {
      REQUIRE(s[k] == Approx(expected[t][k]).margin(1e-15));
      REQUIRE(r.obs[k] == static_cast<float>(expected[t][k]));  // float32 observation
    }
    REQUIRE(r.reward == 1.0);
    REQUIRE_FALSE(r.terminated);
    REQUIRE_FALSE(r.truncated);
  }
}

TEST_CASE("cartpole: termination on the angle, reward 1 on the terminating step", "[cartpole]") {
  Cartpole env;
  env.reset(0);
  env.set_state({0, 0, 0, 0});
  int steps = 0;
  mvrl::StepResult r;
  do {
    r = env.step(Vec{1.0f});
    ++steps;
  } while (!r.terminated);
  REQUIRE(steps == 9);  // hand-computed: theta = -0.2152 < -12 degrees after 9 pushes
  REQUIRE(env.state()[2] == Approx(-0.21518604988500967).margin(1e-12));
  REQUIRE(r.reward == 1.0);
  REQUIRE_FALSE(r.truncated);
  MVRL_REQUIRE_THROWS_CONTAINING(env.step(Vec{1.0f}), "after the episode ended");
}

TEST_CASE("cartpole: termination on the cart position", "[cartpole]") {
  Cartpole env;
  env.reset(0);
  env.set_state({2.39, 1.0, 0.0, 0.0});  // x -> 2.41 > 2.4
  REQUIRE(env.step(Vec{0.0f}).terminated);
  env.reset(0);
  env.set_state({2.39, 0.4, 0.0, 0.0});  // x -> 2.398, still inside
  REQUIRE_FALSE(env.step(Vec{0.0f}).terminated);
}

TEST_CASE("cartpole: v0 truncates at 200 steps, v1 at 500", "[cartpole]") {
  for (auto [version, limit] : {std::pair<std::string, int>{"v0", 200}, {"v1", 500}}) {
    Cartpole env(CartpoleOptions{version, 0});
    REQUIRE(env.spec().max_episode_steps == limit);
    env.reset(3);
    int t = 0;
    mvrl::StepResult r;
    do {
      env.set_state({0, 0, 0, 0});  // keep it balanced by force: only the time limit can end it
      r = env.step(Vec{static_cast<float>(t % 2)});
      ++t;
    } while (!r.terminated && !r.truncated);
    REQUIRE(t == limit);
    REQUIRE(r.truncated);
    REQUIRE_FALSE(r.terminated);
  }
  REQUIRE(Cartpole().spec().reward_threshold == 195.0);
}

TEST_CASE("cartpole: reset draws U(-0.05, 0.05), seeded, bad actions are rejected", "[cartpole]") {
  Cartpole a, b;
  const Vec o1 = a.reset(42), o2 = b.reset(42), o3 = b.reset(43);
  REQUIRE(o1 == o2);
  REQUIRE(o1 != o3);
  for (float v : o1) REQUIRE(std::abs(v) <= 0.05f);
  MVRL_REQUIRE_THROWS_CONTAINING(a.step(Vec{2.0f}), "bad action: expected an integer action in [0, 2), got 2");
  MVRL_REQUIRE_THROWS_CONTAINING(a.step(Vec{0.5f}), "expected an integer action");
  MVRL_REQUIRE_THROWS_CONTAINING(a.step(Vec{0.0f, 1.0f}), "expected one integer action in [0, 2), got 2 values");
  MVRL_REQUIRE_THROWS_CONTAINING(a.step(Vec{NAN}), "expected an integer action");
  Cartpole fresh;
  MVRL_REQUIRE_THROWS_CONTAINING(fresh.step(Vec{0.0f}), "before reset()");
  REQUIRE_THROWS(Cartpole(CartpoleOptions{"v2", 0}));
  const cv::Mat img = a.render();
  REQUIRE(img.rows == 400);
  REQUIRE(img.cols == 600);
}
