// PyBullet's RacecarGymEnv (RacecarBulletEnv-v0) on Bullet's C++ API
// (../shared/specs/envs.md section 3): the car of racecar_differential.urdf
// with its two differentials (gear constraints), velocity-driven rings (20
// rad/s per unit action, force 20) and position-controlled steering (0.5 rad
// per unit action), built as pybullet builds it (racecar_model.h); a ball of
// radius 0.5 at distance U(5, 7) and a uniform angle from the env's RNG; the
// observation is the ball's (x, y) in the car frame, the reward minus the
// chassis-to-ball surface distance; each env step is 50 physics steps of
// 0.01 s, and the substep counter ends episodes after 21 steps, as upstream.
#pragma once

#include <array>
#include <memory>
#include <optional>

#include "envs/env.h"

namespace mvrl {

struct RacecarOptions {
  bool discrete = false;  // Discrete(9) instead of Box(2)
  int64_t max_episode_steps = 1000;
  // Place the ball here (world x, y) instead of at a random distance and angle.
  std::optional<std::array<double, 2>> ball;
  // Gauss-Seidel sweeps of the constraint solver per physics step: 50 is
  // pybullet's default and upstream's; fewer are cheaper and depart from
  // upstream's trajectories (docs/benchmarks.md, RACECAR's solver).
  int solver_iterations = 50;
};

class Racecar : public Env {
 public:
  static constexpr int kActionRepeat = 50;
  static constexpr int kSettleSteps = 100;  // physics steps after spawning, before the first observation
  // The episode ends once the substep counter passes this (step 21 runs 2 substeps).
  static constexpr int kSubstepLimit = 1000;
  static constexpr double kBallMinDistance = 5.0, kBallMaxDistance = 7.0;
  // Upstream draws the angle as 2 * 3.1415925438 * random(), not 2*pi.
  static constexpr double kUpstreamTwoPi = 2.0 * 3.1415925438;
  static constexpr double kNoPointsReward = -1000.0;  // upstream's value when no closest points exist

  explicit Racecar(const RacecarOptions& options = {});
  ~Racecar() override;

  const EnvSpec& spec() const override { return spec_; }
  // Chassis COM x, y, z, yaw, vx, vy, yaw rate; left and right steering
  // angles; ball x, y, z, vx, vy; the physics substep counter (15 values).
  // (save_state() also holds the wheel and gear angles.)
  std::vector<double> state() const override;
  cv::Mat render() const override;  // top view, 480x480 RGB

  // Chassis-to-ball surface distance now (what the reward negates).
  double ball_distance() const;
  // Link masses and local inertia diagonals as built: the chassis, then pybullet's
  // joint indices 0-19 (mass, Ixx, Iyy, Izz each).
  std::vector<std::array<double, 4>> link_inertias() const;

 protected:
  Vec do_reset() override;
  StepResult do_step(const Vec& action) override;
  nlohmann::json save_dynamics() const override;
  void load_dynamics(const nlohmann::json& s) override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  EnvSpec spec_;
  RacecarOptions options_;
};

}  // namespace mvrl
