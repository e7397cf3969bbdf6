// Parking (highway-env's parking-v0): kinematics, reward, success,
// collisions, goal sampling, time limits, goal-conditioned views.
#include <cmath>
#include <set>

#include "envs/parking/parking_env.h"
#include "envs/registry.h"
#include "test_helpers.h"

using namespace mvrl;

namespace {

constexpr double kPi = 3.14159265358979323846;

ParkingEnv make(const std::string& layout) {
  ParkingOptions o;
  o.layout = layout;
  return ParkingEnv(o);
}

}  // namespace

TEST_CASE("parking: kinematic bicycle steps match hand computation", "[parking]") {
  ParkingEnv env = make("2019");
  env.reset(0);
  SECTION("constant speed, no steering: 0.2 s at 10 m/s") {
    env.set_vehicle({0, 0, 0, 10, false, {}});
    env.step({0.0f, 0.0f});
    REQUIRE(env.vehicle().x == Approx(2.0));
    REQUIRE(env.vehicle().y == Approx(0.0).margin(1e-12));
    REQUIRE(env.vehicle().speed == Approx(10.0));
  }
  SECTION("full throttle from rest: positions use the speed at the start of each 1/15 s frame") {
    env.set_vehicle({0, 0, 0, 0, false, {}});
    env.step({1.0f, 0.0f});
    // Frames: v = 0, 1/3, 2/3 -> x = (0 + 1/3 + 2/3) / 15; then v = 1.
    REQUIRE(env.vehicle().x == Approx(1.0 / 15.0));
    REQUIRE(env.vehicle().speed == Approx(1.0));
  }
  SECTION("full left steering at 3 m/s: slip angle atan(tan(pi/4) / 2)") {
    env.set_vehicle({1, 2, 0.3, 3, false, {}});
    env.step({0.0f, 1.0f});
    const double beta = std::atan(0.5);
    double x = 1, y = 2, h = 0.3;
    for (int f = 0; f < 3; ++f) {
      x += 3 * std::cos(h + beta) / 15;
      y += 3 * std::sin(h + beta) / 15;
      h += 3 * std::sin(beta) / 2.5 / 15;
    }
    REQUIRE(env.vehicle().heading == Approx(0.3 + 9 * std::sin(beta) / 37.5));
    REQUIRE(env.vehicle().heading == Approx(h));
    REQUIRE(env.vehicle().x == Approx(x));
    REQUIRE(env.vehicle().y == Approx(y));
  }
  SECTION("actions are clipped to [-1, 1] and the speed clamp holds at 40 m/s") {
    env.set_vehicle({0, 0, 0, 39.9, false, {}});
    env.step({5.0f, 0.0f});
    // Frame 1: 39.9 + 5/15 = 40.233; frame 2: a = min(5, 40 - 40.233); frame 3 the same (held in place).
    const double v1 = 39.9 + 5.0 / 15, v2 = v1 + (40 - v1) / 15, v3 = v2 + (40 - v1) / 15;
    REQUIRE(env.vehicle().speed == Approx(v3));
  }
}

TEST_CASE("parking: observation features and the weighted p-norm reward on hand-made states", "[parking]") {
  ParkingEnv env = make("current");
  env.reset(3);
  env.set_goal_spot(0);  // upper row, x = -26, y = 14, heading +pi/2
  const auto& g = env.spots()[0];
  REQUIRE(g.x == -26.0);
  REQUIRE(g.y == 14.0);
  env.set_vehicle({g.x, g.y, kPi / 2, 0, false, {}});
  const auto d = env.desired_features();
  REQUIRE(d[0] == Approx(-0.26));
  REQUIRE(d[1] == Approx(0.14));
  REQUIRE(d[5] == Approx(1.0));
  REQUIRE(ParkingEnv::goal_reward(env.achieved_features(), d) == Approx(0.0).margin(1e-7));
  // 1 m off in x: L1 = 0.01, reward -0.1 (a success); 2 m: -0.1414 (not).
  env.set_vehicle({g.x + 1, g.y, kPi / 2, 0, false, {}});
  REQUIRE(ParkingEnv::goal_reward(env.achieved_features(), d) == Approx(-0.1));
  env.set_vehicle({g.x + 2, g.y, kPi / 2, 0, false, {}});
  REQUIRE(ParkingEnv::goal_reward(env.achieved_features(), d) == Approx(-std::sqrt(0.02)));
  // 1 m/s along the heading: vx = 0, vy = 1 / 5, weight 0: speed alone costs nothing.
  env.set_vehicle({g.x, g.y, kPi / 2, 1, false, {}});
  REQUIRE(ParkingEnv::goal_reward(env.achieved_features(), d) == Approx(0.0).margin(1e-7));
  // Heading reversed: |dcos| + |dsin| = 2, L1 = 0.04, reward -0.2.
  env.set_vehicle({g.x, g.y, -kPi / 2, 0, false, {}});
  REQUIRE(ParkingEnv::goal_reward(env.achieved_features(), d) == Approx(-0.2));

  SECTION("a step ending inside the threshold terminates with is_success") {
    env.set_vehicle({g.x + 1.0, g.y, kPi / 2, 0, false, {}});
    const StepResult r = env.step({0.0f, 0.0f});
    REQUIRE(r.reward == Approx(-0.1));
    REQUIRE(r.reward > -0.12);
    REQUIRE(r.terminated);
    REQUIRE(r.info.at("is_success") == 1.0);
    // observation == achieved_goal, desired_goal last.
    REQUIRE(r.obs.size() == 18);
    for (int i = 0; i < 6; ++i) REQUIRE(r.obs[static_cast<size_t>(i)] == r.obs[static_cast<size_t>(6 + i)]);
    REQUIRE(r.obs[12] == Approx(-0.26f));
  }
  SECTION("outside it the episode goes on") {
    env.set_vehicle({g.x + 1.5, g.y, kPi / 2, 0, false, {}});
    const StepResult r = env.step({0.0f, 0.0f});
    REQUIRE(r.reward == Approx(-std::sqrt(0.015)));
    REQUIRE_FALSE(r.terminated);
    REQUIRE(r.info.at("is_success") == 0.0);
  }
  SECTION("batched compute_reward equals the env's reward") {
    env.set_vehicle({g.x, g.y, kPi / 2, 0, false, {}});
    const auto a = env.achieved_features();
    auto achieved = torch::tensor(std::vector<double>(a.begin(), a.end())).reshape({1, 6}).repeat({2, 1});
    auto desired = torch::tensor(std::vector<double>(d.begin(), d.end())).reshape({1, 6}).repeat({2, 1});
    achieved[1][0] = achieved[1][0].item<double>() + 0.01;  // 1 m
    const auto r = env.compute_reward(achieved, desired);
    REQUIRE(r[0].item<double>() == Approx(0.0).margin(1e-7));
    REQUIRE(r[1].item<double>() == Approx(-0.1));
    REQUIRE(env.is_success(achieved, desired)[1].item<bool>());
  }
}

TEST_CASE("parking: driving into a wall is a crash with the -5 penalty, the 2019 lot has no walls", "[parking]") {
  SECTION("separating-axis test on rectangles") {
    const ParkingBox a{0, 0, 0, 5, 2}, b{4, 0, 0, 5, 2}, c{6, 0, 0, 5, 2};
    REQUIRE(sat_collision(a, b, {0, 0}, {0, 0}).intersecting);
    const SatResult far = sat_collision(a, c, {0, 0}, {0, 0});
    REQUIRE_FALSE(far.intersecting);
    REQUIRE_FALSE(far.will_intersect);
    // Moving 1.5 m towards c closes the 1 m gap: will intersect, pushed back along -x.
    const SatResult swept = sat_collision(a, c, {1.5, 0}, {0, 0});
    REQUIRE(swept.will_intersect);
    REQUIRE(swept.translation[0] == Approx(-0.5));
    // Rotated 90 degrees, b no longer reaches a's side.
    REQUIRE_FALSE(sat_collision(a, {4.2, 0, kPi / 2, 5, 2}, {0, 0}, {0, 0}).intersecting);
  }
  SECTION("the top wall") {
    ParkingEnv env = make("current");
    env.reset(1);
    REQUIRE(env.walls().size() == 4);
    // Front bumper 0.25 m below the wall's face (y = 20.5), at 5 m/s heading into it.
    env.set_vehicle({0, 18.0 - 0.25, kPi / 2, 5, false, {}});
    const StepResult r = env.step({0.0f, 0.0f});
    REQUIRE(env.vehicle().crashed);
    REQUIRE(r.terminated);
    REQUIRE(r.info.at("crashed") == 1.0);
    REQUIRE(r.info.at("is_success") == 0.0);
    const double goal = ParkingEnv::goal_reward(env.achieved_features(), env.desired_features());
    REQUIRE(r.reward == Approx(goal - 5.0));
    // The impact pushes it back out: it ends below the wall's face.
    REQUIRE(env.vehicle().y + 2.5 <= 20.5 + 0.4);
  }
  SECTION("no walls in the 2019 layout") {
    ParkingEnv env = make("2019");
    env.reset(1);
    REQUIRE(env.walls().empty());
    env.set_vehicle({0, 17.75, kPi / 2, 5, false, {}});
    const StepResult r = env.step({0.0f, 0.0f});
    REQUIRE_FALSE(env.vehicle().crashed);
    REQUIRE(r.info.at("crashed") == 0.0);
  }
}

TEST_CASE("parking: spots, start spot and goal sampling", "[parking]") {
  ParkingEnv cur = make("current"), old = make("2019");
  REQUIRE(cur.spots().size() == 28);
  REQUIRE(old.spots().size() == 30);
  REQUIRE(cur.spots().front().x == -26.0);
  REQUIRE(cur.spots()[13].x == 26.0);
  REQUIRE(old.spots().front().x == -30.0);
  REQUIRE(old.spots()[14].x == 26.0);
  // From (0, 0) the start spot is column 6 (x = -2), upper row when facing up, lower when facing down.
  REQUIRE(cur.closest_spot(0, 0, 1.0) == 6);
  REQUIRE(cur.closest_spot(0, 0, -1.0) == 14 + 6);
  REQUIRE(cur.closest_spot(0, 0, 0.0) == 6);  // a tie goes to the first enumerated lane
  REQUIRE(old.closest_spot(0, 0, 1.0) == 7);   // x = -2 is column 7 there

  std::set<int> goals;
  for (uint64_t s = 0; s < 600; ++s) {
    cur.reset(s);
    const auto& v = cur.vehicle();
    REQUIRE(v.x == 0.0);
    REQUIRE(v.speed == 0.0);
    REQUIRE(v.heading >= 0.0);
    REQUIRE(v.heading < 2 * kPi);
    REQUIRE(cur.goal_spot() != cur.closest_spot(0, 0, v.heading));
    goals.insert(cur.goal_spot());
  }
  REQUIRE(goals.size() == 28);  // every spot is some episode's goal (never the one it starts at)
  std::set<int> old_goals;
  bool start_spot_drawn = false;
  for (uint64_t s = 0; s < 600; ++s) {
    old.reset(s);
    old_goals.insert(old.goal_spot());
    start_spot_drawn = start_spot_drawn || old.goal_spot() == old.closest_spot(0, 0, old.vehicle().heading);
  }
  REQUIRE(old_goals.size() == 30);
  REQUIRE(start_spot_drawn);  // the 2019 code drew from all 30 spots
  ParkingOptions o;
  o.layout = "2019";
  o.goal_from_all_spots = false;
  ParkingEnv strict(o);
  for (uint64_t s = 0; s < 300; ++s) {
    strict.reset(s);
    REQUIRE(strict.goal_spot() != strict.closest_spot(0, 0, strict.vehicle().heading));
  }
}

TEST_CASE("parking: truncation at 500 steps (current) and 100 steps (2019)", "[parking]") {
  for (const auto& [layout, limit] : {std::pair<std::string, int>{"current", 500}, {"2019", 100}}) {
    ParkingEnv env = make(layout);
    env.reset(5);
    REQUIRE(env.spec().max_episode_steps == limit);
    int steps = 0;
    StepResult r;
    do {
      r = env.step({0.0f, 0.0f});  // standing still at the start: neither success nor crash
      ++steps;
      REQUIRE_FALSE(r.terminated);
    } while (!r.truncated);
    INFO(layout);
    REQUIRE(steps == limit);
  }
}

TEST_CASE("parking: save and load state continue identically", "[parking]") {
  auto a = make_env("parking", json{{"layout", "current"}});
  a->reset(11);
  for (int t = 0; t < 7; ++t) a->step({0.8f, 0.3f});
  const json saved = a->save_state();
  std::vector<StepResult> first;
  for (int t = 0; t < 5; ++t) first.push_back(a->step({-0.5f, -0.7f}));
  a->reset();
  const Vec obs_a = a->step({0.1f, 0.1f}).obs;
  auto b = make_env("parking", json{{"layout", "current"}});
  b->load_state(saved);
  for (int t = 0; t < 5; ++t) {
    const StepResult r = b->step({-0.5f, -0.7f});
    REQUIRE(r.obs == first[static_cast<size_t>(t)].obs);
    REQUIRE(r.reward == first[static_cast<size_t>(t)].reward);
  }
  b->reset();  // the RNG came along too: the same next episode
  REQUIRE(b->step({0.1f, 0.1f}).obs == obs_a);
  REQUIRE(b->state().size() == 8);
  REQUIRE_FALSE(b->render().empty());
}

TEST_CASE("parking: the paper's views act on the observation part, goals pass unchanged", "[parking]") {
  json j = {{"name", "parking"},
            {"options", {{"layout", "2019"}}},
            {"views", {{{"name", "original"}, {"type", "identity"}}, {{"name", "noisy"}, {"type", "paper_noisy"}}}}};
  ConfigReader r(j, "env");
  const EnvConfig cfg = read_env_config(r);
  auto env = make_multi_view_env(cfg);
  REQUIRE(env->view_spaces()[0].flat_size() == 18);
  REQUIRE(env->view_spaces()[1].flat_size() == 8 + 12);  // 6 + 2 dummy, then the goals
  const MultiViewObs o = env->reset(2);
  const Vec& plain = o.views[0];
  const Vec& noisy = o.views[1];
  for (int i = 0; i < 12; ++i) REQUIRE(noisy[static_cast<size_t>(8 + i)] == plain[static_cast<size_t>(6 + i)]);
  bool differs = false;
  for (int i = 0; i < 6; ++i) differs = differs || noisy[static_cast<size_t>(i)] != plain[static_cast<size_t>(i)];
  REQUIRE(differs);
  MVRL_REQUIRE_THROWS_CONTAINING(make_env("parking", json{{"layout", "2020"}}), "layout");
}
