// The RACECAR's physics as pybullet builds it from racecar_differential.urdf
// and racecar.py: a 20-link Featherstone car (chassis, steering hinges,
// wheels, sensor links, two differentials of ring, spider and side gears),
// the ball, the plane, the joint motors PyBullet puts on every revolute joint
// and the eight gear constraints, added in upstream's order (the solver is
// Gauss-Seidel: order changes the result). Private to envs/bullet/*.cpp.
#pragma once

#include <BulletDynamics/Featherstone/btMultiBodyGearConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointMotor.h>

#include "envs/bullet/bullet_world.h"

namespace mvrl::bullet {

class RacecarWorld {
 public:
  static constexpr double kGravity = 10.0;
  static constexpr double kTimeStep = 0.01;
  // racecar.py
  static constexpr double kSpeedMultiplier = 20.0;  // ring rad/s per unit speed action
  static constexpr double kDriveForce = 20.0;       // N·m on each differential ring
  static constexpr double kSteerMultiplier = 0.5;   // rad per unit steering action
  static constexpr double kGearForce = 10000.0;     // changeConstraint(maxForce=10000)
  // pybullet's POSITION_CONTROL defaults (setJointMotorControl2)
  static constexpr double kSteerKp = 0.1, kSteerKd = 1.0, kSteerForce = 1e5;
  static constexpr double kBallRadius = 0.5, kBallMass = 10.0;
  static constexpr double kComAhead = 0.2;  // the chassis COM, ahead of its link origin
  // Link indices (pybullet's joint indices: the URDF in depth-first order).
  enum Link {
    kLeftHinge = 0, kLeftFront = 1, kRightHinge = 2, kRightFront = 3, kLaser = 4, kZed = 5,
    kRing = 8, kLeftRear = 12, kRightRear = 14, kRing2 = 15, kNumLinks = 20
  };

  // The car spawns with its link origin at (0, 0, 0.2), facing +x; the ball at (x, y, 1).
  // The constraint solver runs solver_iterations Gauss-Seidel sweeps per physics step.
  RacecarWorld(double ball_x, double ball_y, int solver_iterations);
  RacecarWorld(const RacecarWorld&) = delete;
  RacecarWorld& operator=(const RacecarWorld&) = delete;

  // racecar.applyAction: both rings to speed * 20 rad/s (force 20), both
  // steering hinges to steering * 0.5 rad (position control).
  void apply_action(double speed, double steering);
  void step();  // one stepSimulation of 0.01 s
  // Gauss-Seidel sweeps the solver ran so far, summed over the steps and the islands.
  int64_t solver_sweeps() const { return sweeps_; }

  btMultiBody& car() { return *car_; }
  const btMultiBody& car() const { return *car_; }
  btMultiBody& ball() { return *ball_; }
  const btMultiBody& ball() const { return *ball_; }
  World& world() { return world_; }

  // The chassis COM pose (pybullet's getBasePositionAndOrientation).
  btTransform chassis_pose() const;
  // getClosestPoints(car, ball)[0]: the chassis hull against the ball, signed
  // surface distance (negative in penetration).
  double chassis_ball_distance() const;

 private:
  // Every joint free (velocity control with force 0), as racecar.py's reset.
  void release_motors();

  World world_;
  btMultiBody* car_ = nullptr;
  btMultiBody* ball_ = nullptr;
  btMultiBodyLinkCollider* chassis_collider_ = nullptr;
  btMultiBodyLinkCollider* ball_collider_ = nullptr;
  btMultiBodyJointMotor* motors_[kNumLinks] = {};  // one per revolute joint, null for fixed ones
  int64_t sweeps_ = 0;
};

}  // namespace mvrl::bullet
