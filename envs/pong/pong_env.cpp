#include "envs/pong/pong_env.h"

#include <stdexcept>

#include "envs/views/pong_views.h"

namespace mvrl {

PongEnv::PongEnv(const PongOptions& o) : options_(o), game_(o.game) {
  auto bad = [](const std::string& what) { throw std::invalid_argument("pong: " + what); };
  if (o.obs != "raw" && o.obs != "preprocessed") bad("obs must be \"raw\" or \"preprocessed\", got \"" + o.obs + "\"");
  if (o.frame_skip < 1) bad("frame_skip must be >= 1");
  if (!(o.sticky_action_prob >= 0 && o.sticky_action_prob <= 1)) bad("sticky_action_prob must be in [0, 1]");
  if (o.noop_max < 0) bad("noop_max must be >= 0");
  if (o.frame_cap < 0 || o.max_episode_steps < 0) bad("frame_cap and max_episode_steps must be >= 0");
  spec_.id = "pong";
  spec_.observation_space = o.obs == "raw"
                                ? Space::box({pong::kHeight, pong::kWidth, pong::kChannels}, 0.0f, 255.0f)
                                : Space::box({1, pong::kPreprocessedSize, pong::kPreprocessedSize}, 0.0f, 1.0f);
  spec_.action_space = Space::discrete(pong::kNumActions);
  spec_.max_episode_steps =
      o.max_episode_steps > 0 ? o.max_episode_steps : (o.frame_cap > 0 ? (o.frame_cap + o.frame_skip - 1) / o.frame_skip : 0);
  spec_.reward_threshold = 0;  // Pong defines none
  frame_.resize(pong::kFrameBytes);
}

Vec PongEnv::observe() {
  game_.render(frame_.data());
  if (options_.obs == "raw") return Vec(frame_.begin(), frame_.end());
  Vec out(static_cast<size_t>(pong::kPreprocessedSize * pong::kPreprocessedSize));
  pong::preprocess(frame_.data(), out.data());
  return out;
}

Vec PongEnv::do_reset() {
  game_.reset(rng());
  previous_action_ = pong::kNoop;
  const int64_t noops = options_.noop_max > 0 ? rng().integer(options_.noop_max + 1) : 0;
  for (int64_t k = 0; k < noops * options_.frame_skip; ++k) game_.step(pong::kNoop, rng());
  return observe();
}

StepResult PongEnv::do_step(const Vec& action) {
  const int a = static_cast<int>(action[0]);
  StepResult r;
  for (int k = 0; k < options_.frame_skip && !game_.game_over(); ++k) {
    // Sticky actions as in ALE: each frame may repeat the previous frame's action.
    const bool stick = options_.sticky_action_prob > 0 && rng().bernoulli(options_.sticky_action_prob);
    const int played = stick ? previous_action_ : a;
    previous_action_ = played;
    r.reward += game_.step(played, rng());
  }
  r.terminated = game_.game_over();
  r.obs = observe();
  const auto& s = game_.state();
  r.info = {{"frames", static_cast<double>(s.frame)},
            {"cpu_score", static_cast<double>(s.cpu_score)},
            {"player_score", static_cast<double>(s.player_score)}};
  return r;
}

cv::Mat PongEnv::render() const {
  cv::Mat img(pong::kHeight, pong::kWidth, CV_8UC3);
  game_.render(img.data);
  return img;
}

}  // namespace mvrl
