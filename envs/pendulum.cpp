#include "envs/pendulum.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace mvrl {

namespace {
constexpr double kPi = 3.14159265358979323846;
double angle_normalize(double x) { return std::fmod(std::fmod(x + kPi, 2 * kPi) + 2 * kPi, 2 * kPi) - kPi; }
}  // namespace

Pendulum::Pendulum(const PendulumOptions& o) : g_(o.gravity) {
  spec_.id = "pendulum-v1";
  spec_.observation_space = Space::box({3}, Vec{-1.0f, -1.0f, -8.0f}, Vec{1.0f, 1.0f, 8.0f});
  spec_.action_space = Space::box({1}, -2.0f, 2.0f);
  spec_.max_episode_steps = o.max_episode_steps;
  spec_.reward_threshold = -200.0;  // a commonly used "solved" level; Gym defines none
  // Measured (mvrl_obs_stats --policy-run <pendulum_ppo.json run>/ppo/seed_0 --episodes 100; docs/normalisation.md):
  // random actions, then the trained PPO policy; views normalise with their mixture.
  spec_.set_observation_stats({-0.4183f, -0.0008045f, -0.002735f}, {0.6015f, 0.6806f, 3.488f},
                              {0.8445f, -0.01388f, 0.02495f}, {0.456f, 0.2805f, 1.486f});
}

void Pendulum::set_state(const std::vector<double>& s) {
  if (s.size() != 2) throw std::invalid_argument("pendulum: state must have 2 values (theta, theta_dot)");
  th_ = s[0];
  th_dot_ = s[1];
}

Vec Pendulum::observe() const {
  Vec o;
  observe_into(o);
  return o;
}

void Pendulum::observe_into(Vec& o) const {
  o.resize(3);
  o[0] = static_cast<float>(std::cos(th_));
  o[1] = static_cast<float>(std::sin(th_));
  o[2] = static_cast<float>(th_dot_);
}

Vec Pendulum::do_reset() {
  th_ = rng().uniform(-kPi, kPi);
  th_dot_ = rng().uniform(-1.0, 1.0);
  return observe();
}

StepResult Pendulum::do_step(const Vec& action) {
  StepResult r;
  do_step_into(action, r);
  return r;
}

void Pendulum::do_step_into(const Vec& action, StepResult& r) {
  const double u = std::clamp(static_cast<double>(action[0]), -kMaxTorque, kMaxTorque);
  const double cost = std::pow(angle_normalize(th_), 2) + 0.1 * th_dot_ * th_dot_ + 0.001 * u * u;
  double new_th_dot = th_dot_ + (3.0 * g_ / (2.0 * kLength) * std::sin(th_) + 3.0 / (kMass * kLength * kLength) * u) * kDt;
  new_th_dot = std::clamp(new_th_dot, -kMaxSpeed, kMaxSpeed);
  th_ = th_ + new_th_dot * kDt;
  th_dot_ = new_th_dot;
  observe_into(r.obs);
  r.reward = -cost;
  r.terminated = false;
  r.info.clear();
}

cv::Mat Pendulum::render() const {
  const int S = 500;
  cv::Mat img(S, S, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Point c(S / 2, S / 2);
  const double len = S * 0.4;
  const cv::Point tip(static_cast<int>(c.x + len * std::sin(th_)), static_cast<int>(c.y - len * std::cos(th_)));
  cv::line(img, c, tip, cv::Scalar(204, 77, 77), 20);
  cv::circle(img, c, 6, cv::Scalar(0, 0, 0), cv::FILLED);
  return img;
}

}  // namespace mvrl
