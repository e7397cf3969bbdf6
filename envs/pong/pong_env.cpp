#include "envs/pong/pong_env.h"

#include <stdexcept>

#include "envs/views/pong_views.h"

namespace mvrl {

PongEnv::PongEnv(const PongOptions& o) : options_(o), game_(o.game) {
  auto bad = [](const std::string& what) { throw std::invalid_argument("pong: " + what); };
  if (o.frame_skip < 1) bad("frame_skip must be >= 1");
  if (!(o.sticky_action_prob >= 0 && o.sticky_action_prob <= 1)) bad("sticky_action_prob must be in [0, 1]");
  if (o.noop_max < 0) bad("noop_max must be >= 0");
  if (o.frame_cap < 0 || o.max_episode_steps < 0) bad("frame_cap and max_episode_steps must be >= 0");
  spec_.id = "pong";
  spec_.observation_space = o.obs == PongObs::kRaw
                                ? Space::box({pong::kHeight, pong::kWidth, pong::kChannels}, 0.0f, 255.0f)
                                : Space::box({1, pong::kPreprocessedSize, pong::kPreprocessedSize}, 0.0f, 1.0f);
  spec_.action_space = Space::discrete(pong::kNumActions);
  spec_.max_episode_steps =
      o.max_episode_steps > 0 ? o.max_episode_steps : (o.frame_cap > 0 ? (o.frame_cap + o.frame_skip - 1) / o.frame_skip : 0);
  spec_.reward_threshold = 0;  // Pong defines none
  frame_.resize(pong::kFrameBytes);
}

Vec PongEnv::observe() {
  Vec out;
  observe_into(out);
  return out;
}

void PongEnv::observe_into(Vec& out) {
  game_.render(frame_.data());
  if (options_.obs == PongObs::kRaw) {
    out.assign(frame_.begin(), frame_.end());
    return;
  }
  out.resize(static_cast<size_t>(pong::kPreprocessedSize * pong::kPreprocessedSize));
  pong::preprocess(frame_.data(), out.data());
}

Vec PongEnv::do_reset() {
  game_.reset(rng());
  previous_action_ = pong::kNoop;
  const int64_t noops = options_.noop_max > 0 ? rng().integer(options_.noop_max + 1) : 0;
  for (int64_t k = 0; k < noops * options_.frame_skip; ++k) game_.step(pong::kNoop, rng());
  return observe();
}

StepResult PongEnv::do_step(const Vec& action) {
  StepResult r;
  do_step_into(action, r);
  return r;
}

void PongEnv::do_step_into(const Vec& action, StepResult& r) {
  const int a = static_cast<int>(action[0]);
  r.reward = 0.0;
  for (int k = 0; k < options_.frame_skip && !game_.game_over(); ++k) {
    // Sticky actions as in ALE: each frame may repeat the previous frame's action.
    const bool stick = options_.sticky_action_prob > 0 && rng().bernoulli(options_.sticky_action_prob);
    const int played = stick ? previous_action_ : a;
    previous_action_ = played;
    r.reward += game_.step(played, rng());
  }
  r.terminated = game_.game_over();
  observe_into(r.obs);
  const auto& s = game_.state();
  // The same three keys every step: assigning them reuses the map's nodes.
  if (r.info.size() != 3) r.info.clear();
  r.info["frames"] = static_cast<double>(s.frame);
  r.info["cpu_score"] = static_cast<double>(s.cpu_score);
  r.info["player_score"] = static_cast<double>(s.player_score);
}

cv::Mat PongEnv::render() const {
  cv::Mat img(pong::kHeight, pong::kWidth, CV_8UC3);
  game_.render(img.data);
  return img;
}

nlohmann::json PongEnv::save_dynamics() const {
  const pong::GameState& g = game_.state();
  return {{"ball", {g.ball_x, g.ball_y, g.ball_vx, g.ball_vy}},
          {"ball_visible", g.ball_visible},
          {"serve_timer", g.serve_timer},
          {"serve_direction", g.serve_direction},
          {"paddles", {g.cpu_y, g.player_y}},
          {"paddle_pot", g.paddle_pot},
          {"scores", {g.cpu_score, g.player_score}},
          {"frame", g.frame},
          {"previous_action", previous_action_}};
}

void PongEnv::load_dynamics(const nlohmann::json& s) {
  pong::GameState& g = game_.mutable_state();
  const auto ball = s.at("ball").get<std::vector<double>>();
  const auto paddles = s.at("paddles").get<std::vector<double>>();
  const auto scores = s.at("scores").get<std::vector<int>>();
  if (ball.size() != 4 || paddles.size() != 2 || scores.size() != 2)
    throw std::invalid_argument("pong: saved state has the wrong number of values");
  g.ball_x = ball[0];
  g.ball_y = ball[1];
  g.ball_vx = ball[2];
  g.ball_vy = ball[3];
  g.ball_visible = s.at("ball_visible").get<bool>();
  g.serve_timer = s.at("serve_timer").get<int>();
  g.serve_direction = s.at("serve_direction").get<int>();
  g.cpu_y = paddles[0];
  g.player_y = paddles[1];
  g.paddle_pot = s.at("paddle_pot").get<int32_t>();
  g.cpu_score = scores[0];
  g.player_score = scores[1];
  g.frame = s.at("frame").get<int64_t>();
  previous_action_ = s.at("previous_action").get<int>();
}

}  // namespace mvrl
