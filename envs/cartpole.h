// CartPole, Gym's classic-control equations exactly: explicit Euler with
// tau = 0.02, positions updated from the old velocities, termination at
// |x| > 2.4 or |theta| > 12 degrees checked on the new state, +1 reward on
// every step including the terminating one. v0: 200 steps, v1: 500 steps.
#pragma once

#include "envs/env.h"

namespace mvrl {

struct CartpoleOptions {
  std::string version = "v0";  // "v0" (200 steps, threshold 195) or "v1" (500, 475)
  int64_t max_episode_steps = 0;  // 0 = the version's limit
};

class Cartpole : public Env {
 public:
  static constexpr double kGravity = 9.8;
  static constexpr double kMassCart = 1.0;
  static constexpr double kMassPole = 0.1;
  static constexpr double kTotalMass = kMassCart + kMassPole;
  static constexpr double kHalfLength = 0.5;  // Gym's `length` is half the pole
  static constexpr double kPoleMassLength = kMassPole * kHalfLength;
  static constexpr double kForceMag = 10.0;
  static constexpr double kTau = 0.02;
  static constexpr double kThetaThreshold = 12.0 * 2.0 * 3.14159265358979323846 / 360.0;
  static constexpr double kXThreshold = 2.4;

  explicit Cartpole(const CartpoleOptions& options = {});

  const EnvSpec& spec() const override { return spec_; }
  std::vector<double> state() const override { return {x_, x_dot_, theta_, theta_dot_}; }
  cv::Mat render() const override;

  // Puts the env in a given state (tests, model-based planning checks).
  void set_state(const std::vector<double>& s);

 protected:
  Vec do_reset() override;
  StepResult do_step(const Vec& action) override;
  void do_step_into(const Vec& action, StepResult& out) override;
  nlohmann::json save_dynamics() const override { return state(); }
  void load_dynamics(const nlohmann::json& s) override { set_state(s.get<std::vector<double>>()); }

 private:
  Vec observe() const;
  void observe_into(Vec& out) const;

  EnvSpec spec_;
  double x_ = 0, x_dot_ = 0, theta_ = 0, theta_dot_ = 0;
};

}  // namespace mvrl
