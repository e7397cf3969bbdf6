// Pong as an Env: the game of envs/pong/game.h with Atari's conventions on
// top (ALE/Pong-v5 style): frame skip with summed rewards, optional sticky
// actions per emulated frame, random no-ops at reset, +1/-1 per point, the
// episode ends when a side reaches 21, truncation at a frame cap.
//
// The base observation is either the raw 210x160x3 frame (obs "raw": RGB
// values 0..255 as floats, Gym's layout) or directly the paper's Γo frame
// (obs "preprocessed": [1, 64, 64] in [0, 1]). The raw frame is what the
// pong_* views expect and what Atari agents see; it costs 100,800 floats a
// step, while the game itself keeps its frame as uint8 and, in "preprocessed"
// mode, only ever converts the 4,096 values a model needs. The pong_* views
// accept either base (on a preprocessed base, Γo is the identity).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "envs/env.h"
#include "envs/pong/game.h"

namespace mvrl {

// The base observation: the raw RGB frame, or the paper's 64x64 grey frame.
enum class PongObs { kRaw, kPreprocessed };
inline const std::vector<std::pair<std::string, PongObs>>& pong_obs_names() {
  static const std::vector<std::pair<std::string, PongObs>> names{{"raw", PongObs::kRaw},
                                                                  {"preprocessed", PongObs::kPreprocessed}};
  return names;
}

struct PongOptions {
  PongObs obs = PongObs::kRaw;
  int frame_skip = 4;             // emulated frames per step
  double sticky_action_prob = 0;  // per frame, keep the previous action with this probability (ALE v5: 0.25)
  int noop_max = 3;               // reset plays U{0..noop_max} NOOP steps
  int64_t frame_cap = 108000;     // emulated frames per episode before truncation (0 = none)
  int64_t max_episode_steps = 0;  // steps per episode (0 = frame_cap / frame_skip)
  pong::GameOptions game;
};

class PongEnv : public Env {
 public:
  explicit PongEnv(const PongOptions& options = {});

  const EnvSpec& spec() const override { return spec_; }
  // ball x, y, vx, vy, ball visible, CPU paddle top, player paddle top, CPU
  // score, player score, serve timer, frame (see docs/pong.md).
  std::vector<double> state() const override { return game_.state().to_vector(); }
  cv::Mat render() const override;  // the raw frame, RGB 210x160

  const PongOptions& options() const { return options_; }
  pong::PongGame& game() { return game_; }  // tests place the ball and paddles
  const pong::PongGame& game() const { return game_; }
  // The current frame into a caller's buffer of pong::kFrameBytes (no allocation).
  void render_into(uint8_t* rgb) const { game_.render(rgb); }

 protected:
  Vec do_reset() override;
  StepResult do_step(const Vec& action) override;
  void do_step_into(const Vec& action, StepResult& out) override;
  nlohmann::json save_dynamics() const override;
  void load_dynamics(const nlohmann::json& s) override;

 private:
  Vec observe();
  void observe_into(Vec& out);

  PongOptions options_;
  EnvSpec spec_;
  pong::PongGame game_;
  int previous_action_ = pong::kNoop;
  std::vector<uint8_t> frame_;  // scratch frame, reused every step
};

}  // namespace mvrl
