// The rules and the picture of mvrl's Pong, one emulated frame (1/60 s) at a
// time, with no Env machinery: PongEnv adds frame skip, sticky actions and
// no-ops on top. The layout and colours are Atari Pong's (docs/pong.md and
// shared/specs/envs.md section 5); the physics is our own, since the ROM
// cannot ship. Everything random (serves) comes from the Rng passed in, so a
// game is a pure function of its seed and its inputs.
#pragma once

#include <cstdint>
#include <vector>

#include "core/rng.h"

namespace mvrl::pong {

// Screen geometry (rows y top to bottom, columns x left to right).
constexpr int kHeight = 210, kWidth = 160, kChannels = 3;
constexpr int kFrameBytes = kHeight * kWidth * kChannels;
constexpr int kTopWallBegin = 24, kPlayTop = 34;  // top wall rows 24..33
constexpr int kPlayBottom = 194;                   // bottom wall rows 194..209; play rows 34..193
constexpr int kCpuPaddleX = 16, kPlayerPaddleX = 140, kPaddleWidth = 4, kPaddleHeight = 16;
constexpr int kBallWidth = 2, kBallHeight = 4;
// The paddles may slide half under the walls, as on the Atari.
constexpr double kPaddleMinY = kPlayTop - kPaddleHeight / 2;
constexpr double kPaddleMaxY = kPlayBottom - kPaddleHeight / 2;

struct Rgb {
  uint8_t r, g, b;
};
constexpr Rgb kBackground{144, 72, 17};
constexpr Rgb kWall{236, 236, 236};
constexpr Rgb kBall{236, 236, 236};
constexpr Rgb kCpuColour{213, 130, 74};
constexpr Rgb kPlayerColour{92, 186, 92};

// The six actions of ALE's minimal set for Pong, by Gym index.
enum Action : int { kNoop = 0, kFire = 1, kRight = 2, kLeft = 3, kRightFire = 4, kLeftFire = 5 };
constexpr int kNumActions = 6;

struct GameOptions {
  int points_to_win = 21;
  double cpu_speed = 2.0;         // px per frame, the CPU paddle's top speed
  int cpu_rest_every = 8;         // the CPU paddle stands still one frame in this many (0 = never)
  double serve_speed = 1.5;       // |vx| of a served ball, px per frame
  double speedup = 0.125;         // |vx| gained per paddle hit
  double max_speed = 4.0;         // cap on |vx| (below the paddle width, so no tunnelling)
  double bounce_slope = 2.0;      // |vy| / |vx| when the ball hits a paddle's very end
  int serve_delay = 60;           // frames the ball stays off screen before a serve
};

// Everything that determines the future (besides the Rng): the hidden state.
struct GameState {
  double ball_x = 0, ball_y = 0;   // top-left corner of the ball, px
  double ball_vx = 0, ball_vy = 0;  // px per frame
  bool ball_visible = false;
  int serve_timer = 0;              // frames until the next serve (ball hidden while > 0)
  int serve_direction = 1;          // +1 towards the player (right), -1 towards the CPU
  double cpu_y = 0, player_y = 0;   // top row of each paddle, px
  int32_t paddle_pot = 0;           // the player's potentiometer (ALE paddle units)
  int cpu_score = 0, player_score = 0;
  int64_t frame = 0;                // frames since the game started

  std::vector<double> to_vector() const;  // the layout of Env::state(), see docs/pong.md
};

class PongGame {
 public:
  // ALE's paddle potentiometer: RIGHT lowers it, LEFT raises it, by 23000 a
  // frame, clamped; the paddle's position follows the pot linearly.
  static constexpr int32_t kPotMin = 27450, kPotMax = 790196, kPotStep = 23000;
  static constexpr int32_t kPotStart = 408823;

  explicit PongGame(const GameOptions& options = {});

  void reset(Rng& rng);  // scores 0, paddles centred, first serve in serve_delay frames
  // One frame under `action`; returns +1 (player scored), -1 (CPU scored) or 0.
  int step(int action, Rng& rng);
  bool game_over() const;

  // The current frame, RGB, row-major [210][160][3].
  void render(uint8_t* rgb) const;

  const GameOptions& options() const { return options_; }
  const GameState& state() const { return s_; }
  GameState& mutable_state() { return s_; }  // tests and set-ups place the ball and paddles

 private:
  void move_player(int action);
  void move_cpu();
  void serve(Rng& rng);
  int move_ball();  // returns the point scored, as step()

  GameOptions options_;
  GameState s_;
};

// The player paddle's top row for a potentiometer value.
double paddle_y_for_pot(int32_t pot);

}  // namespace mvrl::pong
