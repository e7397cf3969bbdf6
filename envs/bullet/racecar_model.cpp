#include "envs/bullet/racecar_model.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>

namespace mvrl::bullet {

namespace {

using W = RacecarWorld;

// What pybullet's URDF importer gives every collision shape (gUrdfDefaultCollisionMargin).
constexpr double kMargin = 0.001;
constexpr double kDefaultFriction = 0.5;           // btCollisionObject's, where the URDF has none
constexpr double kSoftStiffness = 3e5, kSoftDamping = 1e3;  // <contact> of the wheels and gears
constexpr double kQuarterTurn = 1.5708, kGearTurn = 1.570795;  // the URDF's two spellings of pi/2
constexpr double kChassisMass = 4.0;
constexpr double kBallRolling = 0.03, kBallSpinning = 0.03;
constexpr double kSteerLimit = 1.0;  // both hinges' URDF limits (rad)

enum class Shape { kNone, kChassis, kWheel, kLaser, kZed, kRing, kGear, kGearFlipped };

// One URDF link and the joint to its parent, in the parent's link frame.
struct LinkSpec {
  int parent;  // -1: the chassis
  enum { kRevolute, kContinuous, kFixed } joint;
  btVector3 xyz, rpy, axis;
  double mass;
  btVector3 com;  // inertial origin in the link frame
  Shape shape;
  double friction;
  bool soft;
};

const btVector3 k0(0, 0, 0), kY(0, 1, 0), kVertical(-1, 0, 0), kWheelAxle(0, 0, -1);
const btVector3 kPitchUp(0, kQuarterTurn, 0), kRollUp(kQuarterTurn, 0, 0);
constexpr double kWheelMass = 0.34055, kWheelOffset = 0.0225, kRingMass = 0.0637, kGearMass = 0.056;
constexpr auto kRev = LinkSpec::kRevolute, kCont = LinkSpec::kContinuous, kFix = LinkSpec::kFixed;

// racecar_differential.urdf, depth first (pybullet's joint indices).
const LinkSpec kLinks[W::kNumLinks] = {
    {-1, kRev, {0.325, 0.1, 0}, kPitchUp, kVertical, 0.1, k0, Shape::kNone, kDefaultFriction, false},
    {0, kCont, k0, kRollUp, kWheelAxle, kWheelMass, {0, 0, -kWheelOffset}, Shape::kWheel, 0.8, true},
    {-1, kCont, {0.325, -0.1, 0}, kPitchUp, kVertical, 0.1, k0, Shape::kNone, kDefaultFriction, false},
    {2, kCont, k0, kRollUp, kWheelAxle, kWheelMass, {0, 0, kWheelOffset}, Shape::kWheel, 0.8, true},
    {-1, kFix, {0.265, 0, 0.075}, k0, k0, 0.13, k0, Shape::kLaser, kDefaultFriction, false},
    {-1, kFix, {0.390, 0, 0.04}, k0, k0, 0.1, k0, Shape::kZed, kDefaultFriction, false},
    {5, kFix, {0, 0.06, 0}, k0, k0, 0.01, k0, Shape::kNone, kDefaultFriction, false},
    {5, kFix, {0, -0.06, 0}, k0, k0, 0.01, k0, Shape::kNone, kDefaultFriction, false},
    {-1, kCont, k0, k0, kY, kRingMass, k0, Shape::kRing, 1.0, true},                      // diff_ring
    {8, kCont, k0, {0, 0, kGearTurn}, kY, kGearMass, k0, Shape::kGear, 1.0, true},        // spider A
    {8, kCont, k0, {0, 0, -kGearTurn}, kY, kGearMass, k0, Shape::kGear, 1.0, true},       // spider B
    {8, kCont, k0, k0, kY, kGearMass, k0, Shape::kGear, 1.0, true},                       // side A
    {11, kFix, {0, 0.1, 0}, kRollUp, k0, kWheelMass, {0, 0, -kWheelOffset}, Shape::kWheel, 0.5, true},
    {8, kCont, k0, k0, kY, kGearMass, k0, Shape::kGearFlipped, 1.0, true},                // side B
    {13, kFix, {0, -0.1, 0}, kRollUp, k0, kWheelMass, {0, 0, kWheelOffset}, Shape::kWheel, 0.5, true},
    {-1, kCont, {0.32, 0, 0}, k0, kY, kRingMass, k0, Shape::kRing, 1.0, true},            // diff2_ring
    {15, kCont, k0, {0, 0, kGearTurn}, kY, kGearMass, k0, Shape::kGear, 1.0, true},
    {15, kCont, k0, {0, 0, -kGearTurn}, kY, kGearMass, k0, Shape::kGear, 1.0, true},
    {15, kCont, k0, k0, kY, kGearMass, k0, Shape::kGear, 1.0, true},
    {15, kCont, k0, k0, kY, kGearMass, k0, Shape::kGearFlipped, 1.0, true},
};

// racecar.py: (link, link, gear ratio, auxiliary link or -1).
struct Gear {
  int a, b;
  double ratio;
  int aux;
};
constexpr Gear kGears[8] = {{9, 11, 1, -1},  {10, 13, -1, -1}, {9, 13, -1, -1}, {16, 18, 1, -1},
                            {16, 19, -1, -1}, {17, 19, -1, -1}, {1, 18, -1, 15}, {3, 19, -1, 15}};

btQuaternion from_rpy(const btVector3& rpy) {
  btQuaternion q;
  q.setEulerZYX(rpy.z(), rpy.y(), rpy.x());  // URDF: R = Rz(yaw) Ry(pitch) Rx(roll)
  return q;
}

// Reduces the points to their hull and gives it the importer's margin.
std::unique_ptr<btConvexHullShape> finish(std::unique_ptr<btConvexHullShape> hull) {
  hull->optimizeConvexHull();
  hull->setMargin(btScalar(kMargin));
  hull->recalcLocalAabb();
  return hull;
}

// The importer's cylinder: a 32-sided hull along z, not an implicit cylinder.
std::unique_ptr<btConvexHullShape> cylinder_hull(double radius, double length) {
  auto hull = std::make_unique<btConvexHullShape>();
  constexpr int kSteps = 32;
  for (int i = 0; i < kSteps; ++i) {
    const double t = SIMD_2_PI * (static_cast<float>(i) / kSteps);
    for (double z : {0.5 * length, -0.5 * length})
      hull->addPoint(btVector3(btScalar(radius * std::sin(t)), btScalar(radius * std::cos(t)), btScalar(z)), false);
  }
  return finish(std::move(hull));
}

// The convex hull of chassis_differential.STL (what the importer collides), in
// the link frame: a 6 cm plate whose outline has rounded rear corners, a
// tapered nose, and 1 cm side rails at y = ±0.1 with half-round ends.
std::unique_ptr<btConvexHullShape> chassis_hull() {
  auto hull = std::make_unique<btConvexHullShape>();
  auto add = [&](double x, double y, double z) { hull->addPoint(btVector3(btScalar(x), btScalar(y), btScalar(z)), false); };
  // Outline arcs of radius 0.02 (centre x, centre |y|, from, to in degrees), sampled every 22.5 degrees.
  const double arcs[3][4] = {{0.345, 0.04, 0, 67.5}, {0.235, 0.07, 67.5, 90}, {-0.02, 0.07, 90, 180}};
  for (const auto& a : arcs)
    for (double deg = a[2]; deg <= a[3] + 1e-9; deg += 22.5) {
      const double t = deg * M_PI / 180;
      for (double s : {1.0, -1.0})
        for (double z : {0.03, -0.03}) add(a[0] + 0.02 * std::cos(t), s * (a[1] + 0.02 * std::sin(t)), z);
    }
  for (int deg = -90; deg <= 90; deg += 30) {
    const double t = deg * M_PI / 180, dx = 0.005 * std::cos(t), z = 0.005 * std::sin(t);
    for (double s : {1.0, -1.0}) {
      add(-dx, s * 0.1, z);
      add(0.325 + dx, s * 0.1, z);
    }
  }
  return finish(std::move(hull));
}

std::unique_ptr<btCompoundShape> compound() {
  auto c = std::make_unique<btCompoundShape>();
  c->setMargin(btScalar(kMargin));
  return c;
}

// The collision shape as the importer builds it: children placed relative to
// the link's inertial frame in a compound, which it drops when that leaves a
// single child at the identity. Links without collision get an empty compound.
btCollisionShape* make_shape(World& world, Shape s, const btVector3& com) {
  auto in_compound = [&](std::unique_ptr<btCollisionShape> child, const btTransform& at) -> btCollisionShape* {
    auto c = compound();
    c->addChildShape(btTransform(btQuaternion(0, 0, 0, 1), -com) * at, world.own(std::move(child)));
    return world.own(std::move(c));
  };
  auto box = [&](double x, double y, double z) {
    auto b = std::make_unique<btBoxShape>(btVector3(btScalar(x / 2), btScalar(y / 2), btScalar(z / 2)));
    b->setMargin(btScalar(kMargin));
    return world.own(std::move(b));
  };
  const btTransform identity = btTransform::getIdentity();
  switch (s) {
    case Shape::kNone: return world.own(compound());
    case Shape::kChassis: return in_compound(chassis_hull(), identity);
    case Shape::kWheel: return world.own(cylinder_hull(0.05, 0.045));  // collision origin = inertial origin
    case Shape::kLaser: return box(0.1, 0.1, 0.1);
    case Shape::kZed: return box(0.033, 0.175, 0.030);
    case Shape::kRing:
      return in_compound(cylinder_hull(0.025, 0.01), btTransform(from_rpy({kGearTurn, 0, 0}), btVector3(0, 0.025, 0)));
    case Shape::kGear:
      return in_compound(cylinder_hull(0.015, 0.01), btTransform(from_rpy({kGearTurn, 0, 0}), btVector3(0, 0.01, 0)));
    case Shape::kGearFlipped:
      return in_compound(cylinder_hull(0.015, 0.01), btTransform(from_rpy({-kGearTurn, 0, 0}), btVector3(0, -0.01, 0)));
  }
  return nullptr;
}

btVector3 inertia_of(const btCollisionShape* shape, double mass) {
  btVector3 inertia(0, 0, 0);
  shape->calculateLocalInertia(btScalar(mass), inertia);  // the importer's rule, not the URDF's figures
  return inertia;
}

// A link's collider, not yet in the world (see insert()).
btMultiBodyLinkCollider* make_collider(World& world, btMultiBody* body, int link, btCollisionShape* shape,
                                       double friction, bool soft) {
  auto* col = world.own(std::make_unique<btMultiBodyLinkCollider>(body, link));
  col->setCollisionShape(shape);
  col->setFriction(btScalar(friction));
  if (soft) col->setContactStiffnessAndDamping(btScalar(kSoftStiffness), btScalar(kSoftDamping));
  if (link < 0)
    body->setBaseCollider(col);
  else
    body->getLink(link).m_collider = col;
  return col;
}

// Adds a collider as the importer does: placed at its link frame (not the
// inertial frame the simulation then moves it to), in pybullet's filter groups
// (bodies collide with everything; self-collision is off per multibody). Where
// the broadphase first sees each box decides which pairs exist and in what
// order, and with it the order the solver visits the contacts.
void insert(World& world, btMultiBodyLinkCollider* col, const btVector3& com) {
  btTransform at = col->getWorldTransform();
  at.setOrigin(at * (-com));
  col->setWorldTransform(at);
  world.world().addCollisionObject(col, btBroadphaseProxy::DefaultFilter, btBroadphaseProxy::AllFilter);
}

}  // namespace

RacecarWorld::RacecarWorld(double ball_x, double ball_y, int solver_iterations)
    // racecarGymEnv never sets deterministicOverlappingPairs.
    : world_(-kGravity, solver_iterations, /*deterministic_pairs=*/false) {
  world_.world().getSolverInfo().m_reportSolverAnalytics = 1;  // counts only; the dynamics are unchanged
  // stadium.sdf's plane: no friction given (Bullet's 0.5), the importer's margin.
  world_.add_ground_plane(kDefaultFriction, 0.0, kMargin, btBroadphaseProxy::StaticFilter,
                          btBroadphaseProxy::AllFilter ^ btBroadphaseProxy::StaticFilter);

  // sphere2.urdf, loaded before the car.
  {
    auto* sphere = world_.own(std::make_unique<btSphereShape>(btScalar(kBallRadius)));
    ball_ = world_.own(std::make_unique<btMultiBody>(0, btScalar(kBallMass), inertia_of(sphere, kBallMass), false, false));
    ball_collider_ = make_collider(world_, ball_, -1, sphere, kDefaultFriction, false);
    ball_collider_->setRollingFriction(btScalar(kBallRolling));
    ball_collider_->setSpinningFriction(btScalar(kBallSpinning));
    ball_->setHasSelfCollision(false);
    ball_->finalizeMultiDof();
    ball_->setBasePos(btVector3(btScalar(ball_x), btScalar(ball_y), 1));
    update_kinematics(*ball_);
    insert(world_, ball_collider_, k0);
    world_.world().addMultiBody(ball_);
  }

  const btVector3 chassis_com(btScalar(kComAhead), 0, 0);
  btCollisionShape* chassis = make_shape(world_, Shape::kChassis, chassis_com);
  car_ = world_.own(std::make_unique<btMultiBody>(kNumLinks, btScalar(kChassisMass), inertia_of(chassis, kChassisMass),
                                                  /*fixedBase=*/false, /*canSleep=*/false));
  chassis_collider_ = make_collider(world_, car_, -1, chassis, kDefaultFriction, false);
  for (int i = 0; i < kNumLinks; ++i) {
    const LinkSpec& l = kLinks[i];
    btCollisionShape* shape = make_shape(world_, l.shape, l.com);
    const btVector3 parent_com = l.parent < 0 ? chassis_com : kLinks[l.parent].com;
    // URDF2Bullet: the joint frame seen from the parent's inertial frame, and
    // from the link's; every inertial frame here is a pure translation.
    const btQuaternion parent_to_this = from_rpy(l.rpy).inverse();
    const btVector3 parent_com_to_pivot = l.xyz - parent_com;
    const btVector3 inertia = inertia_of(shape, l.mass);
    if (l.joint == LinkSpec::kFixed)
      car_->setupFixed(i, btScalar(l.mass), inertia, l.parent, parent_to_this, parent_com_to_pivot, l.com);
    else
      car_->setupRevolute(i, btScalar(l.mass), inertia, l.parent, parent_to_this, l.axis, parent_com_to_pivot, l.com,
                          true);
    make_collider(world_, car_, i, shape, l.friction, l.soft);
  }
  car_->setHasSelfCollision(false);
  car_->finalizeMultiDof();
  car_->setBasePos(btVector3(btScalar(kComAhead), 0, btScalar(0.2)));
  update_kinematics(*car_);
  insert(world_, chassis_collider_, chassis_com);
  for (int i = 0; i < kNumLinks; ++i) insert(world_, car_->getLink(i).m_collider, kLinks[i].com);
  update_kinematics(*car_);
  world_.world().addMultiBody(car_);

  // The left hinge's limit (the importer), a motor on every revolute joint
  // (createJointMotors), then racecar.py's gears: in this order.
  world_.world().addMultiBodyConstraint(
      world_.own(std::make_unique<btMultiBodyJointLimitConstraint>(car_, kLeftHinge, btScalar(-kSteerLimit),
                                                                   btScalar(kSteerLimit))));
  for (int i = 0; i < kNumLinks; ++i) {
    if (kLinks[i].joint == LinkSpec::kFixed) continue;
    auto m = std::make_unique<btMultiBodyJointMotor>(car_, i, 0, btScalar(0), btScalar(1));
    m->setPositionTarget(0, 0);
    m->setVelocityTarget(0, 1);
    motors_[i] = world_.own(std::move(m));
    world_.world().addMultiBodyConstraint(motors_[i]);
    motors_[i]->finalizeMultiDof();
  }
  release_motors();
  for (const Gear& g : kGears) {
    const btMatrix3x3 same = btMatrix3x3::getIdentity();
    auto c = std::make_unique<btMultiBodyGearConstraint>(car_, g.a, car_, g.b, k0, k0, same, same);
    c->setGearRatio(btScalar(g.ratio));
    c->setMaxAppliedImpulse(btScalar(kGearForce * kTimeStep));
    if (g.aux >= 0) c->setGearAuxLink(g.aux);
    world_.world().addMultiBodyConstraint(world_.own(std::move(c)));
  }
}

void RacecarWorld::release_motors() {
  for (auto* m : motors_) {
    if (!m) continue;
    m->setVelocityTarget(0, 1);
    m->setPositionTarget(0, 0);
    m->setRhsClamp(SIMD_INFINITY);
    m->setMaxAppliedImpulse(0);
  }
}

void RacecarWorld::apply_action(double speed, double steering) {
  for (int ring : {kRing, kRing2}) {
    btMultiBodyJointMotor* m = motors_[ring];
    m->setVelocityTarget(btScalar(speed * kSpeedMultiplier), 1);
    m->setPositionTarget(0, 0);
    m->setRhsClamp(SIMD_INFINITY);
    m->setMaxAppliedImpulse(btScalar(kDriveForce * kTimeStep));
  }
  // pybullet clamps a position target to the URDF's limits, which both hinges
  // have (the right one's "continuous" type only drops its limit constraint).
  const double target = std::clamp(steering * kSteerMultiplier, -kSteerLimit, kSteerLimit);
  for (int hinge : {kLeftHinge, kRightHinge}) {
    btMultiBodyJointMotor* m = motors_[hinge];
    m->setVelocityTarget(0, btScalar(kSteerKd));
    m->setPositionTarget(btScalar(target), btScalar(kSteerKp));
    m->setMaxAppliedImpulse(btScalar(kSteerForce * kTimeStep));
  }
}

void RacecarWorld::step() {
  world_.world().stepSimulation(btScalar(kTimeStep), 0, btScalar(kTimeStep));
  // What the solver did on this step (its residual threshold ends the sweeps early).
  btAlignedObjectArray<btSolverAnalyticsData> islands;
  world_.world().getAnalyticsData(islands);
  for (int i = 0; i < islands.size(); ++i) sweeps_ += std::max(0, islands[i].m_numIterationsUsed);
}

btTransform RacecarWorld::chassis_pose() const {
  return btTransform(car_->getWorldToBaseRot().inverse(), car_->getBasePos());
}

double RacecarWorld::chassis_ball_distance() const {
  struct First : btCollisionWorld::ContactResultCallback {
    double distance = std::numeric_limits<double>::infinity();
    bool found = false;
    btScalar addSingleResult(btManifoldPoint& cp, const btCollisionObjectWrapper*, int, int,
                             const btCollisionObjectWrapper*, int, int) override {
      if (!found && cp.getDistance() <= m_closestDistanceThreshold) {
        distance = cp.getDistance();
        found = true;
      }
      return 1;
    }
  } cb;
  cb.m_closestDistanceThreshold = btScalar(10000);
  // A query: it creates a throw-away algorithm and touches no simulation state.
  const_cast<btMultiBodyDynamicsWorld&>(world_.world()).contactPairTest(chassis_collider_, ball_collider_, cb);
  return cb.distance;
}

}  // namespace mvrl::bullet
