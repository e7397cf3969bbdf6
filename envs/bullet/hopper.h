// PyBullet's HopperBulletEnv-v0 on Bullet's C++ API (../shared/specs/envs.md
// section 2): a planar Featherstone multibody (x slide, z slide, pitch, then
// the torso, thigh, leg and foot capsules on three actuated hinges), torque
// control with 75 N·m at |a| = 1, PyBullet's timestep, substeps, solver,
// damping, friction and restitution; the 15-dim observation, the five reward
// terms, termination and the 1000-step limit of pybullet_envs, upstream quirks
// included (each is a named constant below). docs/bullet.md lists what differs.
#pragma once

#include <array>
#include <memory>
#include <optional>

#include "envs/env.h"

namespace mvrl {

struct HopperOptions {
  int64_t max_episode_steps = 1000;
  // Start every episode from these joint angles (thigh, leg, foot; zero
  // velocity) instead of U(-0.1, 0.1), to compare a run step by step with a reference.
  std::optional<std::array<double, 3>> init_joints;
};

class Hopper : public Env {
 public:
  // Scene (scene_stadium / scene_abstract).
  static constexpr double kGravity = 9.8;
  static constexpr double kFrameTime = 0.0165;  // one env step = one stepSimulation; the dt of the rewards
  static constexpr int kSubsteps = 4;            // of 0.004125 s
  static constexpr int kSolverIterations = 5;
  static constexpr double kContactErp = 0.9;
  static constexpr double kFloorFriction = 0.8, kFloorRestitution = 0.5, kFloorMargin = 0.001;
  static constexpr double kBodyFriction = 0.8;  // MJCF friction "0.8 .1 .1", condim 1
  // Actuation: torque = power * power_coef * clip(a, -1, 1) on thigh, leg, foot.
  static constexpr double kMaxTorque = 0.75 * 100.0;
  // Joint limits (rad) of thigh, leg, foot.
  static constexpr double kThighLow = -2.6179938779914944, kThighHigh = 0.0;
  static constexpr double kFootLow = -0.7853981633974483, kFootHigh = 0.7853981633974483;
  static constexpr double kResetJointNoise = 0.1;  // joints start at U(-0.1, 0.1)
  // Rewards (gym_locomotion_envs.WalkerBaseBulletEnv, robot_locomotors.Hopper).
  static constexpr double kAliveZ = 0.8, kAlivePitch = 1.0;
  static constexpr double kElectricityCost = -2.0, kStallTorqueCost = -0.1, kJointsAtLimitCost = -0.1;
  static constexpr double kAtLimit = 0.99;
  static constexpr double kTargetX = 1000.0, kTargetY = 0.0;
  static constexpr double kObsClip = 5.0;

  // Upstream quirks, kept because every published Hopper number has them.
  // The progress "body x" averages over robot.parts, which holds the static
  // floor (x = 0) as an 11th entry, so progress is ~10/11 of the robot's speed.
  static constexpr bool kFloorInBodyXMean = true;
  // The very first reset of an env computes the initial potential before the
  // floor joins robot.parts (10 entries); later ones use 11.
  static constexpr bool kFirstPotentialWithoutFloor = true;
  // The observed foot-contact flag is refreshed after calc_state, so it is one step old.
  static constexpr bool kStaleFootContact = true;
  // The feet-collision cost is commented out upstream: the term is always 0.
  static constexpr bool kFeetCollisionCostDisabled = true;
  // Electricity uses the raw (unclipped) action times the scaled joint speeds.
  static constexpr bool kElectricityUsesRawAction = true;
  // PyBullet's TORQUE_CONTROL adds the torque once per stepSimulation and Bullet
  // clears applied forces after each internal substep, so the torque acts on the
  // first of the 4 substeps only. mvrl steps Bullet the same way.
  static constexpr bool kTorqueOnFirstSubstepOnly = true;
  // pybullet's getLinkState (without computeForwardKinematics) returns the link
  // frames Bullet cached at the start of the last substep, a substep old:
  // every position and orientation in the observation, the progress and the
  // alive test see them (joint angles and speeds are current).
  static constexpr bool kStaleLinkPoses = true;

  explicit Hopper(const HopperOptions& options = {});
  ~Hopper() override;

  const EnvSpec& spec() const override { return spec_; }
  // x slide, z slide, pitch, thigh, leg, foot angles; then their 6 speeds; then
  // the foot contact flag of the last step (13 values).
  std::vector<double> state() const override;
  cv::Mat render() const override;  // side view, 480x360 RGB

  // The link masses and local inertia diagonals (torso, thigh, leg, foot), as built.
  std::vector<double> link_masses() const;
  std::vector<std::array<double, 3>> link_inertias() const;
  // The last step's reward terms (also in StepResult::info under these names).
  static const std::vector<std::string>& reward_terms();

 protected:
  Vec do_reset() override;
  StepResult do_step(const Vec& action) override;
  nlohmann::json save_dynamics() const override;
  void load_dynamics(const nlohmann::json& s) override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  EnvSpec spec_;
  HopperOptions options_;
};

}  // namespace mvrl
