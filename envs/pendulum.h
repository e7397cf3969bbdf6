// Pendulum-v1, Gym's classic-control equations: swing a pole up and hold it
// with a torque in [-2, 2]. Observation (cos th, sin th, th_dot), reward
// -(th^2 + 0.1 th_dot^2 + 0.001 u^2) with th normalised to [-pi, pi),
// 200 steps, never terminates. A quick continuous-control check for PPO.
#pragma once

#include "envs/env.h"

namespace mvrl {

struct PendulumOptions {
  double gravity = 10.0;
  int64_t max_episode_steps = 200;
};

class Pendulum : public Env {
 public:
  static constexpr double kMaxSpeed = 8.0;
  static constexpr double kMaxTorque = 2.0;
  static constexpr double kDt = 0.05;
  static constexpr double kMass = 1.0;
  static constexpr double kLength = 1.0;

  explicit Pendulum(const PendulumOptions& options = {});
  const EnvSpec& spec() const override { return spec_; }
  std::vector<double> state() const override { return {th_, th_dot_}; }
  void set_state(const std::vector<double>& s);
  cv::Mat render() const override;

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
  double g_;
  double th_ = 0, th_dot_ = 0;
};

}  // namespace mvrl
