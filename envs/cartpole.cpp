#include "envs/cartpole.h"

#include <cmath>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace mvrl {

Cartpole::Cartpole(const CartpoleOptions& options) {
  if (options.version != "v0" && options.version != "v1")
    throw std::invalid_argument("cartpole: version must be \"v0\" or \"v1\", got \"" + options.version + "\"");
  const bool v0 = options.version == "v0";
  spec_.id = "cartpole-" + options.version;
  const float big = std::numeric_limits<float>::max();
  const float th = static_cast<float>(kThetaThreshold * 2);
  spec_.observation_space = Space::box({4}, Vec{-4.8f, -big, -th, -big}, Vec{4.8f, big, th, big});
  spec_.action_space = Space::discrete(2);
  spec_.max_episode_steps = options.max_episode_steps > 0 ? options.max_episode_steps : (v0 ? 200 : 500);
  spec_.reward_threshold = v0 ? 195.0 : 475.0;
  // Measured (mvrl_obs_stats --policy-run <cartpole_ppo.json run>/ppo/seed_0 --episodes 300; docs/normalisation.md):
  // random actions, then the trained PPO policy; views normalise with their mixture.
  spec_.set_observation_stats({-0.00517f, -0.001312f, -0.0007485f, -0.01713f}, {0.083f, 0.5332f, 0.09218f, 0.7902f},
                              {0.06894f, 0.03864f, 0.0004516f, -0.000975f}, {0.111f, 0.1427f, 0.007882f, 0.1951f});
}

Vec Cartpole::observe() const {
  Vec o;
  observe_into(o);
  return o;
}

void Cartpole::observe_into(Vec& o) const {
  o.resize(4);
  o[0] = static_cast<float>(x_);
  o[1] = static_cast<float>(x_dot_);
  o[2] = static_cast<float>(theta_);
  o[3] = static_cast<float>(theta_dot_);
}

void Cartpole::set_state(const std::vector<double>& s) {
  if (s.size() != 4) throw std::invalid_argument("cartpole: state must have 4 values");
  x_ = s[0];
  x_dot_ = s[1];
  theta_ = s[2];
  theta_dot_ = s[3];
}

Vec Cartpole::do_reset() {
  // Gym: each component ~ U(-0.05, 0.05).
  x_ = rng().uniform(-0.05, 0.05);
  x_dot_ = rng().uniform(-0.05, 0.05);
  theta_ = rng().uniform(-0.05, 0.05);
  theta_dot_ = rng().uniform(-0.05, 0.05);
  return observe();
}

StepResult Cartpole::do_step(const Vec& action) {
  StepResult r;
  do_step_into(action, r);
  return r;
}

void Cartpole::do_step_into(const Vec& action, StepResult& r) {
  const double force = action[0] == 1.0f ? kForceMag : -kForceMag;
  const double cos_t = std::cos(theta_), sin_t = std::sin(theta_);
  const double temp = (force + kPoleMassLength * theta_dot_ * theta_dot_ * sin_t) / kTotalMass;
  const double theta_acc = (kGravity * sin_t - cos_t * temp) /
                           (kHalfLength * (4.0 / 3.0 - kMassPole * cos_t * cos_t / kTotalMass));
  const double x_acc = temp - kPoleMassLength * theta_acc * cos_t / kTotalMass;
  // Explicit Euler: positions move with the velocities of the previous step.
  x_ = x_ + kTau * x_dot_;
  x_dot_ = x_dot_ + kTau * x_acc;
  theta_ = theta_ + kTau * theta_dot_;
  theta_dot_ = theta_dot_ + kTau * theta_acc;

  observe_into(r.obs);
  r.terminated = x_ < -kXThreshold || x_ > kXThreshold || theta_ < -kThetaThreshold ||
                 theta_ > kThetaThreshold;
  r.reward = 1.0;  // also on the terminating step, as Gym
  r.info.clear();
}

cv::Mat Cartpole::render() const {
  // Gym's geometry: 600x400, world width 4.8 m, cart 50x30 px, pole 10 px wide.
  const int W = 600, H = 400;
  const double scale = W / (2 * kXThreshold * 1.0);
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  const int cart_y = 300;  // pixels from the top (Gym draws at 100 from the bottom)
  const int cx = static_cast<int>(x_ * scale + W / 2.0);
  cv::line(img, {0, cart_y}, {W, cart_y}, cv::Scalar(0, 0, 0), 1);
  cv::rectangle(img, cv::Rect(cx - 25, cart_y - 15, 50, 30), cv::Scalar(0, 0, 0), cv::FILLED);
  const double len = scale * 2 * kHalfLength;
  const cv::Point tip(static_cast<int>(cx + len * std::sin(theta_)),
                      static_cast<int>(cart_y - 7 - len * std::cos(theta_)));
  cv::line(img, {cx, cart_y - 7}, tip, cv::Scalar(202, 152, 101), 10);
  cv::circle(img, {cx, cart_y - 7}, 5, cv::Scalar(129, 132, 203), cv::FILLED);
  return img;
}

}  // namespace mvrl
