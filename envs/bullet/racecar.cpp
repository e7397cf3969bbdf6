#include "envs/bullet/racecar.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointMotor.h>
#include <opencv2/imgproc.hpp>

#include "envs/bullet/bullet_world.h"

namespace mvrl {

namespace {

using bullet::World;

// racecar_differential.urdf, in the chassis COM frame (x forward, y left;
// the COM is 0.2 m ahead of the link origin, the rear axle at the origin).
constexpr double kChassisMass = 4.0;
// The sensor links (laser, zed: 0.13 + 0.1 + 0.01 + 0.01) and the two
// differentials' ring, spider and side gears (2 x 0.0637 + 8 x 0.056) are welded
// or nearly so; mvrl adds their mass to the chassis.
constexpr double kLumpedMass = 0.25 + 2 * 0.0637 + 8 * 0.056;
const btVector3 kChassisInertia(0.01560, 0.05776, 0.07045);  // what pybullet uses (AABB of the mesh)
// A box with that inertia for the chassis mesh (reward and collisions).
const btVector3 kChassisHalf(0.2055, 0.1030, 0.0330);
constexpr double kComAhead = 0.2;
constexpr double kFrontX = 0.325 - kComAhead, kRearX = 0.0 - kComAhead;
constexpr double kHingeY = 0.10, kWheelY = 0.12, kWheelZ = 0.0;
constexpr double kWheelRadius = 0.05, kWheelWidth = 0.045, kWheelMass = 0.34055;
constexpr double kRearFriction = 0.5, kFrontFriction = 0.8;
constexpr double kWheelStiffness = 3e5, kWheelDamping = 1e3;
constexpr double kHingeMass = 0.1;
const btVector3 kHingeInertia(1e-5, 1e-5, 1e-5);  // no collision shape upstream; small URDF-like value
constexpr double kSteerLimit = 1.0;                // left hinge only; the right one is "continuous"
constexpr double kInertiaMargin = 0.04;
// stadium.sdf's plane gives no friction; the importer's default applies.
constexpr double kGroundFriction = 0.5;
constexpr double kBallFriction = 0.5, kBallRolling = 0.03, kBallSpinning = 0.03;
const btVector3 kBallInertia(1, 1, 1);
const btVector3 kSpawn(0, 0, 0.2);  // link origin; the COM is kComAhead further along x

enum Link { kLeftHinge = 0, kLeftFront = 1, kRightHinge = 2, kRightFront = 3, kLeftRear = 4, kRightRear = 5, kLinks = 6 };
constexpr int kWheels[4] = {kLeftFront, kRightFront, kLeftRear, kRightRear};
constexpr int kHinges[2] = {kLeftHinge, kRightHinge};

// Discrete(9) -> (speed, steering), racecarGymEnv.
constexpr float kDiscreteSpeed[9] = {-1, -1, -1, 0, 0, 0, 1, 1, 1};
constexpr float kDiscreteSteer[9] = {-0.6f, 0, 0.6f, -0.6f, 0, 0.6f, -0.6f, 0, 0.6f};

// pybullet's inertia rule for primitives: the box of the AABB grown by the margin.
btVector3 box_inertia(const btVector3& half, double mass) {
  const btVector3 l = (half + btVector3(btScalar(kInertiaMargin), btScalar(kInertiaMargin), btScalar(kInertiaMargin))) *
                      btScalar(2);
  const double k = mass / 12.0;
  return btVector3(btScalar(k * (l.y() * l.y() + l.z() * l.z())), btScalar(k * (l.x() * l.x() + l.z() * l.z())),
                   btScalar(k * (l.x() * l.x() + l.y() * l.y())));
}

}  // namespace

struct Racecar::Impl {
  World world{-kGravity, kSolverIterations};
  btMultiBody* car = nullptr;
  btMultiBody* ball = nullptr;
  btMultiBodyJointMotor* drive[4] = {};
  btMultiBodyJointMotor* steer[2] = {};
  int counter = 0;

  Impl() {
    world.add_ground_plane(kGroundFriction, 0.0, 0.04);
    const btQuaternion same(0, 0, 0, 1);
    const btVector3 zero(0, 0, 0);
    auto mb = std::make_unique<btMultiBody>(kLinks, btScalar(kChassisMass + kLumpedMass), kChassisInertia,
                                            /*fixedBase=*/false, /*canSleep=*/false);
    const btVector3 wheel_half(btScalar(kWheelRadius), btScalar(kWheelWidth / 2), btScalar(kWheelRadius));
    const btVector3 wheel_inertia = box_inertia(wheel_half, kWheelMass);
    const btVector3 up(0, 0, 1), axle(0, 1, 0);
    for (int side = 0; side < 2; ++side) {
      const double s = side == 0 ? 1.0 : -1.0;
      const int hinge = kHinges[side], wheel = hinge + 1;
      mb->setupRevolute(hinge, btScalar(kHingeMass), kHingeInertia, -1, same, up,
                        btVector3(btScalar(kFrontX), btScalar(s * kHingeY), btScalar(kWheelZ)), zero, true);
      mb->setupRevolute(wheel, btScalar(kWheelMass), wheel_inertia, hinge, same, axle,
                        btVector3(0, btScalar(s * (kWheelY - kHingeY)), 0), zero, true);
      mb->setupRevolute(side == 0 ? kLeftRear : kRightRear, btScalar(kWheelMass), wheel_inertia, -1, same, axle,
                        btVector3(btScalar(kRearX), btScalar(s * kWheelY), btScalar(kWheelZ)), zero, true);
    }
    mb->setHasSelfCollision(false);
    mb->finalizeMultiDof();
    car = world.own(std::move(mb));
    world.world().addMultiBody(car);
    world.add_link_collider(car, -1, std::make_unique<btBoxShape>(kChassisHalf), 0.5);
    for (int w : kWheels) {
      auto* col = world.add_link_collider(car, w, std::make_unique<btCylinderShape>(wheel_half),
                                          w == kLeftRear || w == kRightRear ? kRearFriction : kFrontFriction);
      col->setContactStiffnessAndDamping(btScalar(kWheelStiffness), btScalar(kWheelDamping));
    }
    world.world().addMultiBodyConstraint(world.own(std::make_unique<btMultiBodyJointLimitConstraint>(
        car, kLeftHinge, btScalar(-kSteerLimit), btScalar(kSteerLimit))));
    for (int k = 0; k < 4; ++k) {
      drive[k] = world.own(std::make_unique<btMultiBodyJointMotor>(car, kWheels[k], btScalar(0), btScalar(0)));
      world.world().addMultiBodyConstraint(drive[k]);
    }
    for (int k = 0; k < 2; ++k) {
      steer[k] = world.own(std::make_unique<btMultiBodyJointMotor>(car, kHinges[k], btScalar(0), btScalar(0)));
      world.world().addMultiBodyConstraint(steer[k]);
    }

    auto bb = std::make_unique<btMultiBody>(0, btScalar(kBallMass), kBallInertia, false, false);
    bb->finalizeMultiDof();
    ball = world.own(std::move(bb));
    world.world().addMultiBody(ball);
    auto* bc = world.add_link_collider(ball, -1, std::make_unique<btSphereShape>(btScalar(kBallRadius)), kBallFriction,
                                       0.0, bullet::kGroupProp, bullet::kGroupStatic | bullet::kGroupRobot);
    bc->setRollingFriction(btScalar(kBallRolling));
    bc->setSpinningFriction(btScalar(kBallSpinning));
  }

  // Every joint motor starts free (velocity control with force 0), as racecar.py's reset.
  void release_motors() {
    for (auto* m : drive) m->setMaxAppliedImpulse(0);
    for (auto* m : steer) m->setMaxAppliedImpulse(0);
  }

  void apply_action(double speed, double steering) {
    for (auto* m : drive) {
      m->setVelocityTarget(btScalar(speed * kMaxWheelSpeed * kDriveRatio), btScalar(1.0));
      // The ring's torque splits over the two wheels of its differential.
      m->setMaxAppliedImpulse(btScalar(kDriveForce / 2 / kDriveRatio * kTimeStep));
    }
    for (auto* m : steer) {
      m->setPositionTarget(btScalar(steering * kMaxSteer), btScalar(kSteerKp));
      m->setVelocityTarget(0, btScalar(kSteerKd));
      m->setMaxAppliedImpulse(btScalar(kSteerForce * kTimeStep));
    }
  }

  void physics_step() {
    world.world().stepSimulation(btScalar(kTimeStep), 0, btScalar(kTimeStep));
  }

  btTransform chassis_pose() const {
    btTransform t;
    t.setOrigin(car->getBasePos());
    t.setRotation(car->getWorldToBaseRot().inverse());
    return t;
  }

  Vec observe() const {
    const btVector3 p = chassis_pose().inverse() * ball->getBasePos();
    return {static_cast<float>(p.x()), static_cast<float>(p.y())};
  }

  // Signed distance between the chassis box and the ball's surface.
  double distance() const {
    const btVector3 p = chassis_pose().inverse() * ball->getBasePos();
    btVector3 outside(0, 0, 0);
    double inside = 1e30;
    for (int i = 0; i < 3; ++i) {
      const double h = kChassisHalf[i], v = p[i];
      if (std::abs(v) > h) outside[i] = btScalar(std::abs(v) - h);
      inside = std::min(inside, h - std::abs(v));
    }
    const double d = outside.length() > 0 ? outside.length() : -inside;
    return d - kBallRadius;
  }
};

Racecar::Racecar(const RacecarOptions& options) : impl_(std::make_unique<Impl>()), options_(options) {
  if (options.ball && (!std::isfinite((*options.ball)[0]) || !std::isfinite((*options.ball)[1])))
    throw std::invalid_argument("racecar: ball position must be finite");
  spec_.id = options.discrete ? "racecar-discrete" : "racecar";
  spec_.observation_space = Space::box({2}, -1000.0f, 1000.0f);
  spec_.action_space = options.discrete ? Space::discrete(9) : Space::box({2}, -1.0f, 1.0f);
  spec_.max_episode_steps = options.max_episode_steps;
  spec_.reward_threshold = 5.0;
  spec_.obs_mean = {0.0f, 0.0f};
  spec_.obs_std = {5.0f, 5.0f};  // the ball starts 5-7 m away
}

Racecar::~Racecar() = default;

Vec Racecar::do_reset() {
  Impl& m = *impl_;
  btVector3 ball_pos;
  if (options_.ball) {
    ball_pos = btVector3(btScalar((*options_.ball)[0]), btScalar((*options_.ball)[1]), 1);
  } else {
    const double dist = kBallMinDistance + (kBallMaxDistance - kBallMinDistance) * rng().uniform();
    const double ang = kUpstreamTwoPi * rng().uniform();
    ball_pos = btVector3(btScalar(dist * std::sin(ang)), btScalar(dist * std::cos(ang)), 1);
  }
  const btVector3 zero(0, 0, 0);
  const btQuaternion identity(0, 0, 0, 1);
  m.ball->setBasePos(ball_pos);
  m.ball->setWorldToBaseRot(identity);
  m.ball->setBaseVel(zero);
  m.ball->setBaseOmega(zero);
  m.car->setBasePos(kSpawn + btVector3(btScalar(kComAhead), 0, 0));
  m.car->setWorldToBaseRot(identity);
  m.car->setBaseVel(zero);
  m.car->setBaseOmega(zero);
  for (int i = 0; i < kLinks; ++i) {
    m.car->setJointPos(i, 0);
    m.car->setJointVel(i, 0);
  }
  for (btMultiBody* b : {m.car, m.ball}) {
    b->clearForcesAndTorques();
    bullet::update_kinematics(*b);
  }
  m.world.forget_contacts();
  m.release_motors();
  for (int i = 0; i < kSettleSteps; ++i) m.physics_step();
  m.counter = 0;
  return m.observe();
}

StepResult Racecar::do_step(const Vec& a) {
  Impl& m = *impl_;
  double speed, steering;
  if (options_.discrete) {
    const int k = static_cast<int>(a[0]);
    speed = kDiscreteSpeed[k];
    steering = kDiscreteSteer[k];
  } else {
    speed = a[0];  // upstream does not clip the continuous action
    steering = a[1];
  }
  m.apply_action(speed, steering);
  for (int i = 0; i < kActionRepeat; ++i) {
    m.physics_step();
    if (m.counter > kSubstepLimit) break;
    ++m.counter;
  }
  StepResult r;
  r.obs = m.observe();
  // Upstream: -getClosestPoints(car, ball, 10000)[0] distance, the chassis base
  // against the ball; kNoPointsReward only when nothing is within 10 km.
  const double d = m.distance();
  r.reward = d > 10000.0 ? kNoPointsReward : -d;
  // The substep counter is upstream's only end of an episode; it reports done.
  r.terminated = m.counter > kSubstepLimit;
  r.info = {{"distance", d}};
  return r;
}

double Racecar::ball_distance() const { return impl_->distance(); }
double Racecar::chassis_mass() const { return impl_->car->getBaseMass(); }

std::vector<double> Racecar::state() const {
  const Impl& m = *impl_;
  const btVector3 p = m.car->getBasePos(), v = m.car->getBaseVel(), w = m.car->getBaseOmega();
  const btVector3 rpy = bullet::euler_from_quaternion(m.car->getWorldToBaseRot().inverse());
  const btVector3 b = m.ball->getBasePos(), bv = m.ball->getBaseVel();
  return {p.x(), p.y(), p.z(), rpy.z(), v.x(), v.y(), w.z(), m.car->getJointPos(kLeftHinge),
          m.car->getJointPos(kRightHinge), b.x(), b.y(), b.z(), bv.x(), bv.y(), static_cast<double>(m.counter)};
}

nlohmann::json Racecar::save_dynamics() const {
  const Impl& m = *impl_;
  return {{"car", bullet::save_multibody(*m.car)}, {"ball", bullet::save_multibody(*m.ball)}, {"counter", m.counter}};
}

void Racecar::load_dynamics(const nlohmann::json& s) {
  Impl& m = *impl_;
  bullet::load_multibody(*m.car, s.at("car"));
  bullet::load_multibody(*m.ball, s.at("ball"));
  m.world.forget_contacts();
  m.counter = s.at("counter").get<int>();
}

cv::Mat Racecar::render() const {
  const int S = 480;
  const double scale = S / 16.0;  // px per m: the ball starts within 7 m
  cv::Mat img(S, S, CV_8UC3, cv::Scalar(225, 232, 225));
  auto px = [&](double x, double y) {
    // x to the right, y up on the image.
    return cv::Point2f(static_cast<float>(S / 2.0 + x * scale), static_cast<float>(S / 2.0 - y * scale));
  };
  for (int g = -8; g <= 8; ++g) {
    const cv::Scalar grid(205, 212, 205);
    cv::line(img, px(g, -8), px(g, 8), grid, 1);
    cv::line(img, px(-8, g), px(8, g), grid, 1);
  }
  const Impl& m = *impl_;
  const btVector3 b = m.ball->getBasePos();
  cv::circle(img, px(b.x(), b.y()), static_cast<int>(kBallRadius * scale), cv::Scalar(220, 80, 60), cv::FILLED,
             cv::LINE_AA);
  const btTransform t = m.chassis_pose();
  std::vector<cv::Point> box;
  for (auto [sx, sy] : {std::pair{1, 1}, {1, -1}, {-1, -1}, {-1, 1}}) {
    const btVector3 c = t * btVector3(kChassisHalf.x() * sx, kChassisHalf.y() * sy, 0);
    box.push_back(px(c.x(), c.y()));
  }
  cv::fillConvexPoly(img, box, cv::Scalar(40, 90, 200), cv::LINE_AA);
  const btVector3 nose = t * btVector3(kChassisHalf.x() + 0.3, 0, 0), centre = t.getOrigin();
  cv::line(img, px(centre.x(), centre.y()), px(nose.x(), nose.y()), cv::Scalar(20, 20, 20), 2, cv::LINE_AA);
  char text[96];
  std::snprintf(text, sizeof text, "racecar  distance %.2f m  t %lld", impl_->distance(), static_cast<long long>(elapsed_steps()));
  cv::putText(img, text, {10, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(40, 40, 40), 1, cv::LINE_AA);
  return img;
}

}  // namespace mvrl
