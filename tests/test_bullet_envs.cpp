#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

#include <nlohmann/json.hpp>

#include "core/config.h"
#include "envs/bullet/hopper.h"
#include "envs/bullet/racecar.h"
#include "envs/registry.h"
#include "test_helpers.h"

using mvrl::Hopper;
using mvrl::HopperOptions;
using mvrl::Racecar;
using mvrl::RacecarOptions;
using mvrl::StepResult;
using mvrl::Vec;

namespace {

// Upstream's seed-0 start (specs/envs.md 2.5): the joint angles behind the
// measured first observation [.., 1.0075, 0, 1.0329, 0, 0.0262, 0, 0].
HopperOptions upstream_seed0() {
  HopperOptions o;
  o.init_joints = std::array<double, 3>{1.3089969 * 0.0075, 1.3089969 * 0.0329, 0.7853982 * 0.0262};
  return o;
}

// Trajectories recorded from upstream PyBullet (tests/data/record_pybullet_golden.py).
nlohmann::json golden(const std::string& name) {
  const std::string path = std::string(MVRL_SOURCE_DIR) + "/tests/data/" + name;
  std::ifstream in(path);
  if (!in) FAIL("cannot read " << path);
  return nlohmann::json::parse(in);
}

Vec to_vec(const nlohmann::json& j) {
  Vec v;
  for (const auto& x : j) v.push_back(x.get<float>());
  return v;
}

Vec random_action(mvrl::Rng& rng, int n) {
  Vec a(static_cast<size_t>(n));
  for (auto& x : a) x = static_cast<float>(rng.uniform(-1, 1));
  return a;
}

}  // namespace

TEST_CASE("hopper: masses and inertias are PyBullet's", "[hopper]") {
  Hopper env;
  const double mass[4] = {3.6652, 4.0579, 2.7814, 5.3156};
  const double inertia[4][3] = {{0.11264, 0.11264, 0.01979},
                                {0.14517, 0.14517, 0.02191},
                                {0.10690, 0.10690, 0.01187},
                                {0.03544, 0.17191, 0.17191}};
  const auto m = env.link_masses();
  const auto I = env.link_inertias();
  double total = 0;
  for (int b = 0; b < 4; ++b) {
    REQUIRE(m[b] == Approx(mass[b]).margin(1e-4));
    for (int k = 0; k < 3; ++k) REQUIRE(I[b][k] == Approx(inertia[b][k]).margin(1e-5));
    total += m[b];
  }
  REQUIRE(total == Approx(15.82).margin(0.01));
}

TEST_CASE("hopper: zero action from upstream's seed-0 start falls and terminates at step 38", "[hopper]") {
  Hopper env(upstream_seed0());
  const Vec first = env.reset(0);
  const float expected[15] = {0, 0, 1, 0, 0, 0, 0, 0, 1.0075f, 0, 1.0329f, 0, 0.0262f, 0, 0};
  for (int k = 0; k < 15; ++k) REQUIRE(first[k] == Approx(expected[k]).margin(1e-4));
  int steps = 0;
  StepResult r;
  do {
    r = env.step(Vec{0, 0, 0});
    ++steps;
  } while (!r.terminated && steps < 200);
  REQUIRE(steps == 38);  // measured on pybullet 3.2.7
  REQUIRE(r.info.at("alive") == -1.0);  // the terminating step still pays alive = -1
  REQUIRE_FALSE(r.truncated);
  REQUIRE(r.obs[0] + 1.25 < 0.8 + 1e-6);  // fallen below z = 0.8 (or pitched past 1 rad)
}

TEST_CASE("hopper: the first observation after reset", "[hopper]") {
  Hopper env;
  for (uint64_t seed : {0, 1, 2}) {
    const Vec o = env.reset(seed);
    const auto s = env.state();
    REQUIRE(o.size() == 15);
    REQUIRE(o[0] == 0.0f);  // z - initial_z
    REQUIRE(o[1] == Approx(0).margin(1e-6));  // sin(angle to target)
    REQUIRE(o[2] == Approx(1).margin(1e-6));
    for (int k = 3; k < 8; ++k) REQUIRE(o[k] == Approx(0).margin(1e-9));
    for (int j = 0; j < 3; ++j) {
      const double q = s[3 + j];
      REQUIRE(std::abs(q) <= 0.1);  // U(-0.1, 0.1)
      const double rel = j < 2 ? (q + 1.3089969) / 1.3089969 : q / 0.7853982;
      REQUIRE(o[8 + 2 * j] == Approx(rel).margin(1e-5));
      REQUIRE(o[9 + 2 * j] == 0.0f);
    }
    REQUIRE(o[14] == 0.0f);  // no contact flag yet
  }
}

TEST_CASE("hopper: reward terms on a hand-checked step", "[hopper]") {
  Hopper env(upstream_seed0());
  env.reset(0);
  env.step(Vec{0, 0, 0});
  const float contact_before = static_cast<float>(env.state()[12]);
  // Out of range on purpose: the torque clips it, the electricity cost does not.
  const Vec a = {0.5f, -2.0f, 0.3f};
  const StepResult r = env.step(a);
  const auto& i = r.info;
  double sum = 0;
  for (const auto& name : Hopper::reward_terms()) sum += i.at(name);
  REQUIRE(r.reward == Approx(sum).margin(1e-12));
  REQUIRE(i.at("alive") == 1.0);
  REQUIRE(i.at("feet_collision") == 0.0);
  int at_limit = 0;
  float power = 0, square = 0;
  for (int j = 0; j < 3; ++j) {
    if (std::abs(r.obs[8 + 2 * j]) > 0.99f) ++at_limit;
    power += std::abs(a[j] * r.obs[9 + 2 * j]);
    square += a[j] * a[j];
  }
  REQUIRE(i.at("joints_at_limit") == Approx(-0.1 * at_limit));
  REQUIRE(i.at("electricity") == Approx(-2.0 * power / 3 - 0.1 * square / 3).epsilon(1e-6));
  REQUIRE(i.at("electricity") < -0.1 * (0.25 + 4.0 + 0.09) / 3 + 1e-9);  // the raw -2.0 counts
  // Progress is the change of -distance/dt: about the speed of the 11-part mean x.
  REQUIRE(std::abs(i.at("progress")) < 5.0);
  // The observed foot contact is the flag of the previous step.
  REQUIRE(r.obs[14] == contact_before);
}

TEST_CASE("hopper: the first potential of an env's first episode omits the floor (upstream quirk)", "[hopper]") {
  Hopper env(upstream_seed0());
  env.reset(0);
  const StepResult first = env.step(Vec{0, 0, 0});
  env.reset(0);
  const StepResult second_ep_first = env.step(Vec{0, 0, 0});
  REQUIRE(first.obs == second_ep_first.obs);  // same dynamics
  REQUIRE(first.info.at("alive") == second_ep_first.info.at("alive"));
  // 10 vs 11 parts in the mean: the first progress differs by about
  // (sum x / 10 - sum x / 11) / dt; the second episode's is just the motion.
  REQUIRE(first.info.at("progress") != Approx(second_ep_first.info.at("progress")).margin(1e-3));
  REQUIRE(std::abs(second_ep_first.info.at("progress")) < 0.2);
}

TEST_CASE("hopper: joints stay within their limits under random torques", "[hopper]") {
  Hopper env;
  mvrl::Rng rng(7);
  env.reset(3);
  int t_in_episode = 0;
  for (int t = 0; t < 400; ++t) {
    const StepResult r = env.step(random_action(rng, 3));
    ++t_in_episode;
    const auto s = env.state();
    // The start may sit up to 0.1 rad outside, and Bullet's limits are soft
    // constraints (5 solver iterations, torque on the first substep), so a
    // full-torque kick overshoots by ~0.1 rad for a step before it is pushed back.
    if (t_in_episode > 3) {
      REQUIRE(s[3] >= Hopper::kThighLow - 0.15);
      REQUIRE(s[3] <= Hopper::kThighHigh + 0.15);
      REQUIRE(s[4] >= Hopper::kThighLow - 0.15);
      REQUIRE(s[4] <= Hopper::kThighHigh + 0.15);
      REQUIRE(s[5] >= Hopper::kFootLow - 0.15);
      REQUIRE(s[5] <= Hopper::kFootHigh + 0.15);
    }
    for (float x : r.obs) REQUIRE(std::abs(x) <= 5.0f);
    if (r.terminated || r.truncated) {
      env.reset();
      t_in_episode = 0;
    }
  }
}

TEST_CASE("hopper: deterministic under a seed, state save/restore, bad actions", "[hopper]") {
  auto run = [](Hopper& env, uint64_t seed, int steps) {
    mvrl::Rng rng(11);
    std::vector<Vec> obs{env.reset(seed)};
    for (int t = 0; t < steps; ++t) {
      const StepResult r = env.step(random_action(rng, 3));
      obs.push_back(r.obs);
      if (r.terminated) obs.push_back(env.reset());
    }
    return obs;
  };
  Hopper a, b;
  REQUIRE(run(a, 5, 60) == run(b, 5, 60));
  REQUIRE(run(a, 5, 60) == run(b, 5, 60));  // and again after history

  Hopper env(upstream_seed0());
  env.reset(0);
  for (int t = 0; t < 10; ++t) env.step(Vec{0, 0, 0});
  const auto saved = env.save_state();
  std::vector<Vec> ref;
  for (int t = 0; t < 10; ++t) ref.push_back(env.step(Vec{0, 0, 0}).obs);
  Hopper other(upstream_seed0());
  other.load_state(saved);
  REQUIRE(other.elapsed_steps() == 10);
  for (int t = 0; t < 10; ++t) {
    const Vec o = other.step(Vec{0, 0, 0}).obs;
    // Contact warm-start caches are not part of the state (as pybullet's restoreState).
    for (size_t k = 0; k < o.size(); ++k) REQUIRE(o[k] == Approx(ref[t][k]).margin(2e-3));
  }

  MVRL_REQUIRE_THROWS_CONTAINING(env.step(Vec{0, 0}), "expected 3 values");
  MVRL_REQUIRE_THROWS_CONTAINING(env.step(Vec{0, NAN, 0}), "not finite");
}

TEST_CASE("racecar: full throttle drives forward at about 0.95 m/s", "[racecar]") {
  RacecarOptions o;
  o.ball = std::array<double, 2>{-6.0, 0.0};  // behind, out of the way
  Racecar env(o);
  env.reset(0);
  const auto s0 = env.state();
  REQUIRE(s0[0] == Approx(0.1975).margin(0.01));  // settled chassis COM (0.1975, 0, 0.0509)
  REQUIRE(s0[2] == Approx(0.0509).margin(0.005));
  for (int t = 0; t < 4; ++t) env.step(Vec{1, 0});
  const auto s1 = env.state();
  for (int t = 0; t < 4; ++t) env.step(Vec{1, 0});
  const auto s2 = env.state();
  const double speed = (s2[0] - s1[0]) / (4 * 0.5);
  REQUIRE(speed == Approx(0.95).margin(0.03));
  REQUIRE(std::abs(s2[1]) < 0.1);
  REQUIRE(std::abs(s2[3]) < 0.05);
}

TEST_CASE("racecar: positive steering turns left and negative right, discrete actions", "[racecar]") {
  RacecarOptions o;
  o.ball = std::array<double, 2>{-6.0, 0.0};
  Racecar env(o);
  env.reset(0);
  env.step(Vec{1, 1});
  env.step(Vec{1, 1});
  REQUIRE(env.state()[3] > 0.3);  // yaw, counter-clockwise
  REQUIRE(env.state()[1] > 0.1);
  env.reset(0);
  env.step(Vec{1, -1});
  env.step(Vec{1, -1});
  REQUIRE(env.state()[3] < -0.3);

  o.discrete = true;
  Racecar d(o);
  REQUIRE(d.spec().action_space.is_discrete());
  REQUIRE(d.spec().action_space.n == 9);
  d.reset(0);
  d.step(Vec{8});  // forward, steer +0.6
  d.step(Vec{8});
  REQUIRE(d.state()[7] == Approx(0.3).margin(0.02));  // 0.6 * 0.5 rad
  REQUIRE(d.state()[3] > 0.1);
  MVRL_REQUIRE_THROWS_CONTAINING(d.step(Vec{9}), "integer action");
  MVRL_REQUIRE_THROWS_CONTAINING(env.step(Vec{1}), "expected 2 values");
  MVRL_REQUIRE_THROWS_CONTAINING(env.step(Vec{NAN, 0}), "not finite");
}

TEST_CASE("racecar: driving at the ball reduces the distance, 21-step episodes", "[racecar]") {
  Racecar env;
  for (uint64_t seed : {0, 1}) {
    Vec obs = env.reset(seed);
    const auto s = env.state();
    const double ball_r = std::hypot(s[9], s[10]);
    REQUIRE(ball_r >= 4.9);
    REQUIRE(ball_r <= 7.1);
    REQUIRE(s[11] == Approx(0.5).margin(0.01));  // settled on the ground
    double first_distance = env.ball_distance(), last = first_distance;
    int steps = 0;
    StepResult r;
    do {
      // Steer towards the ball seen in the car frame.
      const float steer = static_cast<float>(std::clamp(std::atan2(obs[1], obs[0]) / 0.5, -1.0, 1.0));
      r = env.step(Vec{1.0f, steer});
      obs = r.obs;
      ++steps;
      REQUIRE(r.reward == Approx(-r.info.at("distance")));
      last = r.info.at("distance");
    } while (!r.terminated && steps < 50);
    REQUIRE(steps == 21);  // the substep counter passes 1000 on step 21
    REQUIRE(env.state()[14] == 1001);
    REQUIRE_FALSE(r.truncated);
    REQUIRE(last < first_distance - 3.0);
  }
}

TEST_CASE("racecar: deterministic under a seed, save/restore, registry options", "[racecar]") {
  auto run = [](Racecar& env, uint64_t seed) {
    std::vector<Vec> obs{env.reset(seed)};
    for (int t = 0; t < 4; ++t) obs.push_back(env.step(Vec{0.8f, 0.3f * static_cast<float>(t % 3 - 1)}).obs);
    return obs;
  };
  Racecar a, b;
  REQUIRE(run(a, 9) == run(b, 9));
  REQUIRE(run(a, 9) != run(a, 10));

  const auto saved = a.save_state();
  const Vec ref = a.step(Vec{1, 0.5f}).obs;
  Racecar c;
  c.load_state(saved);
  const Vec got = c.step(Vec{1, 0.5f}).obs;
  REQUIRE(got[0] == Approx(ref[0]).margin(1e-2));
  REQUIRE(got[1] == Approx(ref[1]).margin(1e-2));

  auto env = mvrl::make_env("racecar", mvrl::json{{"discrete", true}, {"ball", {3.0, 4.0}}});
  REQUIRE(env->spec().action_space.n == 9);
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::make_env("racecar", mvrl::json{{"ball", {1.0}}}), "ball");
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::make_env("hopper", mvrl::json{{"init_joints", {0.0, 0.0}}}), "init_joints");
  REQUIRE(mvrl::make_env("hopper")->spec().max_episode_steps == 1000);

  // The solver option reaches the world: upstream's 50 sweeps by default, fewer change the trajectory.
  RacecarOptions fifty, five;
  fifty.solver_iterations = 50;
  five.solver_iterations = 5;
  Racecar explicit_fifty(fifty), few(five);
  REQUIRE(run(explicit_fifty, 9) == run(b, 9));
  REQUIRE(run(few, 9) != run(b, 9));
  // Each step reports the sweeps Bullet ran per physics step (at most the option's count, and some).
  const double sweeps_fifty = explicit_fifty.step(Vec{0.5f, 0}).info.at("solver_sweeps");
  const double sweeps_five = few.step(Vec{0.5f, 0}).info.at("solver_sweeps");
  REQUIRE(sweeps_five >= 1);
  REQUIRE(sweeps_five <= 5 + 2);
  REQUIRE(sweeps_fifty > sweeps_five);
  REQUIRE(sweeps_fifty <= 50 + 2);
  MVRL_REQUIRE_THROWS_CONTAINING(mvrl::make_env("racecar", mvrl::json{{"solver_iterations", 0}}), "solver_iterations");
  auto from_config = mvrl::make_env("racecar", mvrl::json{{"solver_iterations", 5}});
  Racecar& configured = dynamic_cast<Racecar&>(*from_config);
  Racecar again(five);
  REQUIRE(run(configured, 9) == run(again, 9));
}

// ---------------------------------------------------------------------------
// Against upstream PyBullet (pybullet_envs unmodified, bullet3 6c888f4).

TEST_CASE("hopper: random-action episodes match upstream PyBullet", "[hopper][golden]") {
  const auto g = golden("pybullet_hopper.json");
  REQUIRE(g.at("episodes").size() >= 5);
  int ep = 0;
  double worst_obs = 0, worst_progress_share = 0;  // printed for docs/bullet.md
  for (const auto& e : g.at("episodes")) {
    CAPTURE(ep++);
    const auto q = e.at("init_joints").get<std::vector<double>>();
    HopperOptions o;
    o.init_joints = std::array<double, 3>{q[0], q[1], q[2]};
    Hopper env(o);  // a fresh env: its first episode, as upstream's
    const auto& obs = e.at("obs");
    const auto& rewards = e.at("rewards");
    const auto& actions = e.at("actions");
    auto check_obs = [&](const Vec& got, size_t t) {
      const Vec want = to_vec(obs[t]);
      for (size_t k = 0; k < want.size(); ++k) {
        CAPTURE(t, k);
        REQUIRE(got[k] == Approx(want[k]).margin(0.01));
        worst_obs = std::max(worst_obs, static_cast<double>(std::abs(got[k] - want[k])));
      }
    };
    check_obs(env.reset(0), 0);
    int steps = 0;
    StepResult r;
    do {
      const size_t t = static_cast<size_t>(steps);
      r = env.step(to_vec(actions[t]));
      ++steps;
      CAPTURE(steps);
      if (t + 1 < obs.size()) check_obs(r.obs, t + 1);
      const auto& w = rewards[t];
      REQUIRE(r.info.at("alive") == w[0].get<double>());
      const double progress = w[1].get<double>();
      // 5% of upstream's value; 0.01 absolute where it is near zero.
      REQUIRE(r.info.at("progress") == Approx(progress).margin(std::max(0.05 * std::abs(progress), 0.01)));
      if (std::abs(progress) > 0.05)
        worst_progress_share = std::max(worst_progress_share, std::abs(r.info.at("progress") - progress) / std::abs(progress));
      REQUIRE(r.info.at("electricity") == Approx(w[2].get<double>()).margin(0.01));
      REQUIRE(r.info.at("joints_at_limit") == Approx(w[3].get<double>()).margin(1e-9));
    } while (!r.terminated && steps < static_cast<int>(actions.size()));
    REQUIRE(r.terminated);
    REQUIRE(steps == e.at("length").get<int>());
  }
  std::printf("hopper vs pybullet: %d episodes, max |obs| error %.2g (first 10 steps), max progress error %.2g%% "
              "of upstream's, lengths equal\n", ep, worst_obs, 100 * worst_progress_share);
}

TEST_CASE("racecar: masses and inertias are PyBullet's", "[racecar][golden]") {
  const auto g = golden("pybullet_racecar.json");
  Racecar env;
  const auto built = env.link_inertias();
  const auto& links = g.at("links");
  REQUIRE(built.size() == links.size());
  for (size_t i = 0; i < links.size(); ++i) {
    CAPTURE(i, links[i].at("name").get<std::string>());
    REQUIRE(built[i][0] == Approx(links[i].at("mass").get<double>()).epsilon(1e-6));
    for (int k = 0; k < 3; ++k)
      REQUIRE(built[i][1 + k] == Approx(links[i].at("inertia")[k].get<double>()).epsilon(1e-4).margin(1e-12));
  }
}

// Upstream's car is chaotic: spawned 1-2 nm away, it ends 0.03-0.9 m from its
// own trajectory within the episode ("upstream_spread", recorded per step).
// mvrl builds the same physics (its settled car matches to 1e-14 m), so round-off
// alone separates them; the tolerance is the 0.1 m plus twice that floor.
TEST_CASE("racecar: the ball in the car frame follows upstream PyBullet within its own chaos", "[racecar][golden]") {
  const auto g = golden("pybullet_racecar.json");
  REQUIRE(g.at("runs").size() >= 5);
  // Printed, so that `mvrl_tests "[golden]"` shows the margins docs/bullet.md quotes.
  std::printf("racecar vs pybullet: run, max |ball in car frame| error (m) and step, max |reward| error, "
              "upstream's nm-spread max, step 1 error, first step over 0.1 m\n");
  for (const auto& run : g.at("runs")) {
    const std::string kind = run.at("kind").get<std::string>();
    CAPTURE(kind);
    RacecarOptions o;
    o.ball = std::array<double, 2>{run.at("ball")[0].get<double>(), run.at("ball")[1].get<double>()};
    Racecar env(o);
    const auto& obs = run.at("obs");
    const auto& actions = run.at("actions");
    const auto spread = run.at("upstream_spread").get<std::vector<double>>();
    REQUIRE(actions.size() == 21);
    REQUIRE(spread.size() == 22);
    std::vector<double> off, reward_off;
    std::vector<bool> done;
    auto offset = [&](const Vec& got, size_t t) {
      return std::hypot(got[0] - obs[t][0].get<double>(), got[1] - obs[t][1].get<double>());
    };
    off.push_back(offset(env.reset(0), 0));
    for (size_t t = 0; t < actions.size(); ++t) {
      const StepResult r = env.step(to_vec(actions[t]));
      off.push_back(offset(r.obs, t + 1));
      reward_off.push_back(std::abs(r.reward - run.at("reward")[t].get<double>()));
      done.push_back(r.terminated);
    }
    const auto worst = std::max_element(off.begin(), off.end());
    int first_over = -1;
    for (size_t t = 0; t < off.size() && first_over < 0; ++t)
      if (off[t] > 0.1) first_over = static_cast<int>(t);
    std::printf("  %-12s %.3f (step %2d)  %.3f  %.3f  %.4f  %d\n", kind.c_str(), *worst,
                static_cast<int>(worst - off.begin()), *std::max_element(reward_off.begin(), reward_off.end()),
                *std::max_element(spread.begin(), spread.end()), off[1], first_over);
    CHECK(off[0] < 1e-5);  // the settled car (the files round to 1e-6)
    CHECK(off[1] < 0.05);  // one step: chaos has barely begun
    for (size_t t = 0; t < off.size(); ++t) {
      CAPTURE(t);
      const double tolerance = 0.1 + 2 * spread[t];
      CHECK(off[t] < tolerance);
      if (t > 0) CHECK(reward_off[t - 1] < tolerance);
    }
    CHECK(done == run.at("done").get<std::vector<bool>>());
  }
}
