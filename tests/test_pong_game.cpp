#include <set>

#include "envs/pong/pong_env.h"
#include "envs/registry.h"
#include "test_helpers.h"

using namespace mvrl;
using namespace mvrl::pong;

namespace {

// A game with the ball in play where the test puts it.
GameState& place_ball(PongGame& g, double x, double y, double vx, double vy) {
  GameState& s = g.mutable_state();
  s.ball_visible = true;
  s.serve_timer = 0;
  s.ball_x = x;
  s.ball_y = y;
  s.ball_vx = vx;
  s.ball_vy = vy;
  return s;
}

PongOptions no_noops() {
  PongOptions o;
  o.noop_max = 0;
  return o;
}

}  // namespace

TEST_CASE("pong: the ball bounces off the top and bottom walls", "[pong]") {
  PongGame g;
  Rng rng(1);
  g.reset(rng);
  place_ball(g, 80, 35, 1, -2);  // reaches y = 33, one row into the wall
  REQUIRE(g.step(kNoop, rng) == 0);
  REQUIRE(g.state().ball_y == 35.0);  // reflected about the wall at 34
  REQUIRE(g.state().ball_vy == 2.0);
  REQUIRE(g.state().ball_x == 81.0);

  place_ball(g, 80, kPlayBottom - kBallHeight - 1, 1, 3);  // bottom edge would reach 196
  g.step(kNoop, rng);
  REQUIRE(g.state().ball_y == kPlayBottom - kBallHeight - 2.0);  // 192 reflected about 190
  REQUIRE(g.state().ball_vy == -3.0);
}

TEST_CASE("pong: the paddles return the ball, angled by where they are hit", "[pong]") {
  PongGame g;
  Rng rng(2);
  g.reset(rng);
  const double py = g.state().player_y;
  SECTION("centre hit: flat return, faster") {
    place_ball(g, kPlayerPaddleX - kBallWidth - 1, py + 6, 2, 0);  // ball centre = paddle centre
    g.step(kNoop, rng);
    REQUIRE(g.state().ball_vx == -(2 + GameOptions{}.speedup));
    REQUIRE(g.state().ball_vy == Approx(0.0).margin(1e-9));
    REQUIRE(g.state().ball_x == kPlayerPaddleX - kBallWidth);
  }
  SECTION("hit near the bottom end: steep return downwards") {
    place_ball(g, kPlayerPaddleX - kBallWidth - 1, py + 14, 2, 0);
    g.step(kNoop, rng);
    REQUIRE(g.state().ball_vx < 0);
    REQUIRE(g.state().ball_vy > 1.0);
  }
  SECTION("the CPU paddle returns it too") {
    GameState& s = place_ball(g, kCpuPaddleX + kPaddleWidth + 1, 100, -2, 0);
    s.cpu_y = 100 - 6;
    g.step(kNoop, rng);
    REQUIRE(g.state().ball_vx > 2);
    REQUIRE(g.state().ball_x == kCpuPaddleX + kPaddleWidth);
  }
  SECTION("the speed is capped") {
    place_ball(g, kPlayerPaddleX - kBallWidth - 1, py + 6, GameOptions{}.max_speed, 0);
    g.step(kNoop, rng);
    REQUIRE(g.state().ball_vx == -GameOptions{}.max_speed);
  }
}

TEST_CASE("pong: a missed ball is a point, the next serve follows", "[pong]") {
  PongEnv env(no_noops());
  env.reset(3);
  SECTION("the player misses: reward -1") {
    // The player's paddle at the very top, the ball low and heading right.
    GameState& s = place_ball(env.game(), 154, 170, 2, 0);
    s.paddle_pot = PongGame::kPotMin;
    s.player_y = paddle_y_for_pot(s.paddle_pot);
    auto r = env.step({static_cast<float>(kRight)});
    REQUIRE(r.reward == -1.0);
    REQUIRE(env.game().state().cpu_score == 1);
    REQUIRE(env.game().state().player_score == 0);
    REQUIRE_FALSE(env.game().state().ball_visible);
    REQUIRE_FALSE(r.terminated);
    // Served again after serve_delay frames, towards the player who lost the point.
    for (int k = 0; k < GameOptions{}.serve_delay / 4 + 1; ++k) env.step({0});
    REQUIRE(env.game().state().ball_visible);
    REQUIRE(env.game().state().ball_vx > 0);
  }
  SECTION("the CPU misses: reward +1") {
    GameState& s = place_ball(env.game(), 6, 170, -2, 0);  // already past the CPU's face
    s.cpu_y = kPaddleMinY;
    auto r = env.step({0});
    REQUIRE(r.reward == 1.0);
    REQUIRE(env.game().state().player_score == 1);
  }
}

TEST_CASE("pong: the episode ends when a side reaches 21", "[pong]") {
  PongEnv env(no_noops());
  env.reset(4);
  GameState& s = place_ball(env.game(), 154, 170, 2, 0);
  s.paddle_pot = PongGame::kPotMin;
  s.player_y = paddle_y_for_pot(s.paddle_pot);
  s.cpu_score = 20;
  s.player_score = 7;
  auto r = env.step({static_cast<float>(kRight)});
  REQUIRE(r.reward == -1.0);
  REQUIRE(r.terminated);
  REQUIRE(env.game().state().cpu_score == 21);
  REQUIRE_THROWS_AS(env.step({0}), std::logic_error);
}

TEST_CASE("pong: actions and observation follow Atari's conventions", "[pong]") {
  PongEnv env(no_noops());
  REQUIRE(env.spec().action_space.n == 6);
  REQUIRE(env.spec().observation_space.shape == std::vector<int64_t>{210, 160, 3});
  REQUIRE(env.spec().max_episode_steps == 27000);  // 108000 frames / 4
  env.reset(5);
  const double y0 = env.game().state().player_y;
  env.step({static_cast<float>(kRight)});  // RIGHT = up
  const double y1 = env.game().state().player_y;
  REQUIRE(y1 < y0);
  env.step({static_cast<float>(kLeftFire)});  // LEFTFIRE = down
  REQUIRE(env.game().state().player_y == Approx(y0));
  REQUIRE(env.game().state().frame == 8);  // frame skip 4
  REQUIRE_THROWS_AS(env.step({6}), std::invalid_argument);
  REQUIRE(env.state().size() == 11);
}

TEST_CASE("pong: the frame has Atari Pong's layout and colours", "[pong]") {
  PongEnv env(no_noops());
  env.reset(6);
  GameState& s = place_ball(env.game(), 80, 100, 1, 0);
  s.cpu_y = 60;
  s.player_score = 12;
  const cv::Mat f = env.render();
  REQUIRE(f.rows == 210);
  REQUIRE(f.cols == 160);
  auto px = [&](int y, int x) {
    const cv::Vec3b v = f.at<cv::Vec3b>(y, x);
    return std::vector<int>{v[0], v[1], v[2]};
  };
  REQUIRE(px(150, 60) == std::vector<int>{144, 72, 17});    // background
  REQUIRE(px(24, 5) == std::vector<int>{236, 236, 236});    // top wall
  REQUIRE(px(33, 5) == std::vector<int>{236, 236, 236});
  REQUIRE(px(34, 5) == std::vector<int>{144, 72, 17});
  REQUIRE(px(194, 5) == std::vector<int>{236, 236, 236});   // bottom wall
  REQUIRE(px(209, 159) == std::vector<int>{236, 236, 236});
  REQUIRE(px(100, 80) == std::vector<int>{236, 236, 236});  // ball, 2x4
  REQUIRE(px(103, 81) == std::vector<int>{236, 236, 236});
  REQUIRE(px(104, 80) == std::vector<int>{144, 72, 17});
  REQUIRE(px(100, 82) == std::vector<int>{144, 72, 17});
  REQUIRE(px(60, 16) == std::vector<int>{213, 130, 74});    // CPU paddle, x 16..19, 16 rows
  REQUIRE(px(75, 19) == std::vector<int>{213, 130, 74});
  REQUIRE(px(76, 19) == std::vector<int>{144, 72, 17});
  REQUIRE(px(60, 20) == std::vector<int>{144, 72, 17});
  const int py = static_cast<int>(std::floor(s.player_y));
  REQUIRE(px(py, 140) == std::vector<int>{92, 186, 92});  // player paddle, x 140..143
  REQUIRE(px(py + 15, 143) == std::vector<int>{92, 186, 92});
  REQUIRE(px(py, 144) == std::vector<int>{144, 72, 17});
  // Scores: "0" in orange over x 36..47, "12" in green over x 104..127.
  REQUIRE(px(1, 36) == std::vector<int>{213, 130, 74});
  REQUIRE(px(1, 127) == std::vector<int>{92, 186, 92});
  REQUIRE(px(1, 115) == std::vector<int>{92, 186, 92});  // the tens digit "1"
}

TEST_CASE("pong: deterministic under a seed, with sticky actions and no-ops", "[pong]") {
  PongOptions o;
  o.sticky_action_prob = 0.25;
  auto run = [&](uint64_t seed) {
    PongEnv env(o);
    env.reset(seed);
    Rng actions(99);
    std::vector<double> trace;
    for (int t = 0; t < 1500; ++t) {
      auto r = env.step({static_cast<float>(actions.integer(6))});
      for (double v : env.state()) trace.push_back(v);
      trace.push_back(r.reward);
      if (r.terminated || r.truncated) env.reset();
    }
    return trace;
  };
  REQUIRE(run(7) == run(7));
  REQUIRE(run(7) != run(8));

  // Up to 3 no-op steps (of 4 frames) at reset.
  std::set<int64_t> starts;
  for (uint64_t seed = 0; seed < 40; ++seed) {
    PongEnv env(o);
    env.reset(seed);
    starts.insert(env.game().state().frame);
  }
  REQUIRE(starts == std::set<int64_t>{0, 4, 8, 12});
}

TEST_CASE("pong: a random agent loses most points, a tracking agent can win", "[pong]") {
  // Four games each; returns {player points, CPU points, games won}.
  auto play = [](bool tracking) {
    std::vector<int> totals{0, 0, 0};
    for (uint64_t seed = 0; seed < 4; ++seed) {
      PongEnv env(no_noops());
      env.reset(seed);
      Rng rng(100 + seed);
      for (;;) {
        int a = static_cast<int>(rng.integer(6));
        if (tracking) {
          // Meet the ball with the paddle's lower end: a steep return the CPU struggles to reach.
          const GameState& s = env.game().state();
          const double target = s.ball_y + kBallHeight / 2.0 - 8.0;
          const double centre = s.player_y + kPaddleHeight / 2.0;
          a = centre > target + 2 ? kRight : centre < target - 2 ? kLeft : kNoop;
        }
        auto r = env.step({static_cast<float>(a)});
        if (r.terminated || r.truncated) break;
      }
      totals[0] += env.game().state().player_score;
      totals[1] += env.game().state().cpu_score;
      totals[2] += env.game().state().player_score == 21;
    }
    return totals;
  };
  const std::vector<int> random = play(false);
  REQUIRE(random[1] == 4 * 21);
  REQUIRE(random[0] <= 4 * 3);  // Atari Pong's random agent scores about 0.3 points a game
  const std::vector<int> tracking = play(true);
  REQUIRE(tracking[0] >= 4 * 10);
  REQUIRE(tracking[2] >= 1);
}

TEST_CASE("pong: registry options are checked", "[pong]") {
  auto env = make_env("pong", json{{"obs", "preprocessed"}, {"sticky_action_prob", 0.25}, {"frame_cap", 4000}});
  REQUIRE(env->spec().observation_space.shape == std::vector<int64_t>{1, 64, 64});
  REQUIRE(env->spec().max_episode_steps == 1000);
  MVRL_REQUIRE_THROWS_CONTAINING(make_env("pong", json{{"noop_max", 31}}), "env.options.noop_max");
  MVRL_REQUIRE_THROWS_CONTAINING(make_env("pong", json{{"obs", "gray"}}), "env.options.obs");
  MVRL_REQUIRE_THROWS_CONTAINING(make_env("pong", json{{"sticky", 0.1}}), "sticky");
}
