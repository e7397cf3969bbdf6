#include "envs/pong/game.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

namespace mvrl::pong {

namespace {

// The static part of every frame (background, walls), built once.
const std::array<uint8_t, kFrameBytes>& static_frame() {
  static const std::array<uint8_t, kFrameBytes> f = [] {
    std::array<uint8_t, kFrameBytes> a{};
    for (int y = 0; y < kHeight; ++y) {
      const bool wall = (y >= kTopWallBegin && y < kPlayTop) || y >= kPlayBottom;
      const Rgb c = wall ? kWall : kBackground;
      for (int x = 0; x < kWidth; ++x) {
        uint8_t* p = &a[static_cast<size_t>((y * kWidth + x) * kChannels)];
        p[0] = c.r;
        p[1] = c.g;
        p[2] = c.b;
      }
    }
    return a;
  }();
  return f;
}

// Fills rows [y0, y1) x columns [x0, x1), clipped to the rows [clip_top, clip_bottom) and the screen.
void fill(uint8_t* rgb, int x0, int x1, int y0, int y1, Rgb c, int clip_top = 0, int clip_bottom = kHeight) {
  x0 = std::max(x0, 0);
  x1 = std::min(x1, kWidth);
  y0 = std::max(y0, clip_top);
  y1 = std::min(y1, clip_bottom);
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      uint8_t* p = rgb + (y * kWidth + x) * kChannels;
      p[0] = c.r;
      p[1] = c.g;
      p[2] = c.b;
    }
}

// A blocky 3x5 digit font, each cell drawn 4x4 px: digits are 12x20 px at rows 1..20.
constexpr const char* kDigits[10][5] = {
    {"111", "101", "101", "101", "111"}, {"001", "001", "001", "001", "001"},
    {"111", "001", "111", "100", "111"}, {"111", "001", "111", "001", "111"},
    {"101", "101", "111", "001", "001"}, {"111", "100", "111", "001", "111"},
    {"111", "100", "111", "101", "111"}, {"111", "001", "001", "001", "001"},
    {"111", "101", "111", "101", "111"}, {"111", "101", "111", "001", "111"}};
constexpr int kCell = 4, kDigitTop = 1, kDigitWidth = 3 * kCell;

void draw_digit(uint8_t* rgb, int digit, int x_left, Rgb c) {
  for (int r = 0; r < 5; ++r)
    for (int k = 0; k < 3; ++k)
      if (kDigits[digit][r][k] == '1')
        fill(rgb, x_left + k * kCell, x_left + (k + 1) * kCell, kDigitTop + r * kCell, kDigitTop + (r + 1) * kCell, c);
}

// Units digit right-aligned so that it ends at x_units_right (exclusive); a
// tens digit (scores >= 10) to its left.
void draw_score(uint8_t* rgb, int score, int x_units_right, Rgb c) {
  const int units_left = x_units_right - kDigitWidth;
  draw_digit(rgb, score % 10, units_left, c);
  if (score >= 10) draw_digit(rgb, (score / 10) % 10, units_left - kDigitWidth, c);
}

int floor_int(double v) { return static_cast<int>(std::floor(v)); }

}  // namespace

std::vector<double> GameState::to_vector() const {
  return {ball_x, ball_y, ball_vx, ball_vy, ball_visible ? 1.0 : 0.0, cpu_y, player_y,
          static_cast<double>(cpu_score), static_cast<double>(player_score), static_cast<double>(serve_timer),
          static_cast<double>(frame)};
}

double paddle_y_for_pot(int32_t pot) {
  const double u = static_cast<double>(pot - PongGame::kPotMin) / (PongGame::kPotMax - PongGame::kPotMin);
  return kPaddleMinY + u * (kPaddleMaxY - kPaddleMinY);
}

PongGame::PongGame(const GameOptions& o) : options_(o) {
  auto bad = [](const std::string& what) { throw std::invalid_argument("pong: " + what); };
  if (o.points_to_win < 1 || o.points_to_win > 99) bad("points_to_win must be in [1, 99]");
  if (!(o.cpu_speed >= 0)) bad("cpu_speed must be >= 0");
  if (o.cpu_rest_every < 0) bad("cpu_rest_every must be >= 0");
  if (!(o.serve_speed > 0 && o.serve_speed <= o.max_speed)) bad("serve_speed must be in (0, max_speed]");
  // Faster than the paddle width per frame, the ball could pass through a paddle between frames.
  if (!(o.max_speed > 0 && o.max_speed <= kPaddleWidth)) bad("max_speed must be in (0, 4]");
  if (!(o.speedup >= 0)) bad("speedup must be >= 0");
  if (!(o.bounce_slope >= 0)) bad("bounce_slope must be >= 0");
  if (o.serve_delay < 1) bad("serve_delay must be >= 1");
}

void PongGame::reset(Rng& rng) {
  s_ = GameState{};
  s_.paddle_pot = kPotStart;
  s_.player_y = paddle_y_for_pot(s_.paddle_pot);
  s_.cpu_y = (kPlayTop + kPlayBottom) / 2.0 - kPaddleHeight / 2.0;
  s_.serve_timer = options_.serve_delay;
  s_.serve_direction = rng.bernoulli(0.5) ? 1 : -1;
}

bool PongGame::game_over() const {
  return s_.cpu_score >= options_.points_to_win || s_.player_score >= options_.points_to_win;
}

void PongGame::move_player(int action) {
  // RIGHT (and RIGHTFIRE) moves the paddle up, LEFT down; FIRE does nothing here.
  if (action == kRight || action == kRightFire) s_.paddle_pot = std::max(kPotMin, s_.paddle_pot - kPotStep);
  if (action == kLeft || action == kLeftFire) s_.paddle_pot = std::min(kPotMax, s_.paddle_pot + kPotStep);
  s_.player_y = paddle_y_for_pot(s_.paddle_pot);
}

void PongGame::move_cpu() {
  // Tracks the ball's centre (the field's centre while no ball is in play),
  // at most cpu_speed a frame and not at all one frame in cpu_rest_every:
  // steep, fast balls get past it.
  const int rest = options_.cpu_rest_every;
  if (rest > 0 && s_.frame % rest == rest - 1) return;
  const double target = (s_.ball_visible ? s_.ball_y + kBallHeight / 2.0 : (kPlayTop + kPlayBottom) / 2.0) -
                        kPaddleHeight / 2.0;
  const double d = std::clamp(target - s_.cpu_y, -options_.cpu_speed, options_.cpu_speed);
  s_.cpu_y = std::clamp(s_.cpu_y + d, kPaddleMinY, kPaddleMaxY);
}

void PongGame::serve(Rng& rng) {
  s_.ball_visible = true;
  s_.ball_x = kWidth / 2.0 - kBallWidth / 2.0;
  s_.ball_y = rng.uniform(kPlayTop + 20.0, kPlayBottom - 20.0 - kBallHeight);
  s_.ball_vx = s_.serve_direction * options_.serve_speed;
  s_.ball_vy = rng.uniform(-0.75, 0.75) * options_.serve_speed;
}

int PongGame::move_ball() {
  const double x0 = s_.ball_x, y0 = s_.ball_y;
  double x = x0 + s_.ball_vx, y = y0 + s_.ball_vy;
  // Walls reflect the ball (position and vertical velocity).
  if (y < kPlayTop) {
    y = 2.0 * kPlayTop - y;
    s_.ball_vy = -s_.ball_vy;
  } else if (y + kBallHeight > kPlayBottom) {
    y = 2.0 * (kPlayBottom - kBallHeight) - y;
    s_.ball_vy = -s_.ball_vy;
  }
  // A paddle is hit when the ball's leading edge crosses the paddle's face
  // this frame while the two overlap vertically at the crossing.
  auto hit = [&](double face, double lead0, double lead1, double paddle_y) -> bool {
    const bool crosses = (lead0 - face) * (lead1 - face) <= 0 && lead0 != lead1 && lead0 != face;
    if (!crosses) return false;
    const double f = (face - lead0) / (lead1 - lead0);
    const double yc = y0 + f * (y - y0);
    if (yc + kBallHeight <= paddle_y || yc >= paddle_y + kPaddleHeight) return false;
    // Where it hits sets the angle: the centre returns it flat, the ends steep.
    const double half = (kPaddleHeight + kBallHeight) / 2.0;
    const double offset = std::clamp((yc + kBallHeight / 2.0 - (paddle_y + kPaddleHeight / 2.0)) / half, -1.0, 1.0);
    const double speed = std::min(std::abs(s_.ball_vx) + options_.speedup, options_.max_speed);
    s_.ball_vx = s_.ball_vx > 0 ? -speed : speed;
    s_.ball_vy = offset * options_.bounce_slope * speed;
    y = yc;
    return true;
  };
  if (s_.ball_vx > 0 && hit(kPlayerPaddleX, x0 + kBallWidth, x + kBallWidth, s_.player_y))
    x = kPlayerPaddleX - kBallWidth;
  else if (s_.ball_vx < 0 && hit(kCpuPaddleX + kPaddleWidth, x0, x, s_.cpu_y))
    x = kCpuPaddleX + kPaddleWidth;
  s_.ball_x = x;
  s_.ball_y = y;

  // Off the screen: a point. The scorer serves, towards the side that lost it.
  int point = 0;
  if (x + kBallWidth <= 0) point = +1;
  if (x >= kWidth) point = -1;
  if (point != 0) {
    (point > 0 ? s_.player_score : s_.cpu_score) += 1;
    s_.ball_visible = false;
    s_.serve_timer = options_.serve_delay;
    s_.serve_direction = point > 0 ? -1 : +1;
  }
  return point;
}

int PongGame::step(int action, Rng& rng) {
  if (action < 0 || action >= kNumActions)
    throw std::invalid_argument("pong: action must be in 0..5, got " + std::to_string(action));
  if (game_over()) return 0;
  move_player(action);
  move_cpu();
  int point = 0;
  if (s_.ball_visible) {
    point = move_ball();
  } else if (--s_.serve_timer <= 0) {
    serve(rng);
  }
  ++s_.frame;
  return point;
}

void PongGame::render(uint8_t* rgb) const {
  std::memcpy(rgb, static_frame().data(), kFrameBytes);
  draw_score(rgb, s_.cpu_score, 48, kCpuColour);
  draw_score(rgb, s_.player_score, 128, kPlayerColour);
  auto paddle = [&](int x, double top, Rgb c) {
    const int y = floor_int(top);
    fill(rgb, x, x + kPaddleWidth, y, y + kPaddleHeight, c, kPlayTop, kPlayBottom);
  };
  paddle(kCpuPaddleX, s_.cpu_y, kCpuColour);
  paddle(kPlayerPaddleX, s_.player_y, kPlayerColour);
  if (s_.ball_visible) {
    const int x = floor_int(s_.ball_x), y = floor_int(s_.ball_y);
    fill(rgb, x, x + kBallWidth, y, y + kBallHeight, kBall, kPlayTop, kPlayBottom);
  }
}

}  // namespace mvrl::pong
