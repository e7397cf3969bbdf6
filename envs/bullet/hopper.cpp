#include "envs/bullet/hopper.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <BulletCollision/CollisionShapes/btMultiSphereShape.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <opencv2/imgproc.hpp>

#include "envs/bullet/bullet_world.h"

namespace mvrl {

namespace {

using bullet::World;

// Links of the multibody. PyBullet's MJCF import gives every joint a massless
// dummy link with the body welded to it by a fixed joint; a body welded to a
// massless link is one rigid body, so mvrl folds each pair into one link. The
// dummies' positions still enter the observation (see body_x_mean()).
enum Link { kSlideX = 0, kSlideZ = 1, kTorso = 2, kThigh = 3, kLeg = 4, kFoot = 5, kNumLinks = 6 };
constexpr int kActuated[3] = {kThigh, kLeg, kFoot};

// hopper.xml, global coordinates at the initial pose (the root sits at the origin).
struct Capsule {
  btVector3 from, to;
  double radius;
};
const Capsule kGeoms[4] = {{{0, 0, 1.45}, {0, 0, 1.05}, 0.05},     // torso
                           {{0, 0, 1.05}, {0, 0, 0.60}, 0.05},     // thigh
                           {{0, 0, 0.60}, {0, 0, 0.10}, 0.04},     // leg
                           {{-0.13, 0, 0.10}, {0.26, 0, 0.10}, 0.06}};  // foot
// Hinge pivots: pitch at the root origin (MJCF pos "0 0 0"), then thigh, leg, foot.
const btVector3 kPivots[4] = {{0, 0, 0}, {0, 0, 1.05}, {0, 0, 0.60}, {0, 0, 0.10}};
constexpr double kDensity = 1000.0;      // the MJCF importer's default
constexpr double kInertiaMargin = 0.04;  // Bullet's collision margin, added to each side of the AABB

btVector3 midpoint(const Capsule& c) { return (c.from + c.to) * btScalar(0.5); }

double capsule_mass(const Capsule& c) {
  const double h = (c.to - c.from).length(), r = c.radius;
  return kDensity * (M_PI * r * r * h + 4.0 / 3.0 * M_PI * r * r * r);
}

// What PyBullet actually uses: the box inertia of the capsule's AABB grown by
// the margin (the importer's compound-shape approximation), not the capsule's.
btVector3 aabb_inertia(const Capsule& c, double mass) {
  const btVector3 half = (c.to - c.from).absolute() * btScalar(0.5) +
                         btVector3(btScalar(c.radius + kInertiaMargin), btScalar(c.radius + kInertiaMargin),
                                   btScalar(c.radius + kInertiaMargin));
  const btVector3 l = half * btScalar(2);
  const double k = mass / 12.0;
  return btVector3(btScalar(k * (l.y() * l.y() + l.z() * l.z())), btScalar(k * (l.x() * l.x() + l.z() * l.z())),
                   btScalar(k * (l.x() * l.x() + l.y() * l.y())));
}

double joint_low(int j) { return j == 2 ? Hopper::kFootLow : Hopper::kThighLow; }
double joint_high(int j) { return j == 2 ? Hopper::kFootHigh : Hopper::kThighHigh; }

}  // namespace

struct Hopper::Impl {
  World world{-kGravity, kSolverIterations};
  btMultiBody* body = nullptr;
  btCollisionObject* floor = nullptr;
  btMultiBodyLinkCollider* colliders[4] = {};  // torso, thigh, leg, foot
  double initial_z = 0;
  double potential = 0;
  float foot_contact = 0;  // the flag the next observation shows (one step old, kStaleFootContact)
  bool had_reset = false;  // for kFirstPotentialWithoutFloor

  Impl() {
    world.world().getSolverInfo().m_erp2 = btScalar(kContactErp);
    floor = world.add_ground_plane(kFloorFriction, kFloorRestitution, kFloorMargin);
    auto mb = std::make_unique<btMultiBody>(kNumLinks, btScalar(0), btVector3(0, 0, 0), /*fixedBase=*/true,
                                            /*canSleep=*/false);
    const btQuaternion same(0, 0, 0, 1);
    const btVector3 zero(0, 0, 0);
    mb->setupPrismatic(kSlideX, 0, zero, -1, same, btVector3(1, 0, 0), zero, zero, true);
    mb->setupPrismatic(kSlideZ, 0, zero, kSlideX, same, btVector3(0, 0, 1), zero, zero, true);
    btVector3 parent_com = zero;  // the slides' frames sit at the root origin
    for (int b = 0; b < 4; ++b) {
      const Capsule& g = kGeoms[b];
      const double m = capsule_mass(g);
      const btVector3 com = midpoint(g);
      // Pitch turns about +y; thigh, leg and foot about -y (hopper.xml).
      const btVector3 axis = b == 0 ? btVector3(0, 1, 0) : btVector3(0, -1, 0);
      mb->setupRevolute(kTorso + b, btScalar(m), aabb_inertia(g, m), kTorso + b - 1, same, axis,
                        kPivots[b] - parent_com, com - kPivots[b], true);
      parent_com = com;
    }
    mb->setHasSelfCollision(false);
    mb->finalizeMultiDof();
    body = world.own(std::move(mb));
    world.world().addMultiBody(body);
    for (int b = 0; b < 4; ++b) {
      const Capsule& g = kGeoms[b];
      const btVector3 com = midpoint(g);
      // A capsule by "fromto" is imported as a two-sphere hull (btMultiSphereShape).
      btVector3 centres[2] = {g.from - com, g.to - com};
      btScalar radii[2] = {btScalar(g.radius), btScalar(g.radius)};
      colliders[b] = world.add_link_collider(body, kTorso + b, std::make_unique<btMultiSphereShape>(centres, radii, 2),
                                             kBodyFriction);
    }
    for (int j = 0; j < 3; ++j)
      world.world().addMultiBodyConstraint(world.own(std::make_unique<btMultiBodyJointLimitConstraint>(
          body, kActuated[j], btScalar(joint_low(j)), btScalar(joint_high(j)))));
  }

  btVector3 link_pos(int link) const { return body->getLink(link).m_cachedWorldTransform.getOrigin(); }
  btVector3 pivot_pos(int link) const {
    const btMultibodyLink& l = body->getLink(link);
    return l.m_cachedWorldTransform * (-l.m_dVector);
  }

  // robot.parts of pybullet_envs: the 6 dummy links (3 at the root slides'
  // position, 3 at the hinge pivots), the 4 bodies and, quirk, the floor.
  btVector3 body_xy_mean(bool with_floor) const {
    // The dummies' frames, like every link's, are the cached ones (kStaleLinkPoses),
    // not the slide's current coordinate.
    const double x_slide = link_pos(kSlideX).x();
    btVector3 sum(btScalar(3 * x_slide), 0, 0);
    for (int link : {kTorso, kThigh, kLeg, kFoot}) sum += link_pos(link);
    for (int link : {kThigh, kLeg, kFoot}) sum += pivot_pos(link);
    const int parts = with_floor ? 11 : 10;  // the floor adds (0, 0, 0)
    sum /= btScalar(parts);
    return btVector3(sum.x(), sum.y(), 0);
  }

  struct Calc {
    Vec obs;
    float speeds[3];
    int at_limit = 0;
    double z = 0, pitch = 0;
  };

  Calc calc_state(bool floor_in_parts) {
    Calc c;
    c.obs.resize(15);
    float j[6];
    for (int k = 0; k < 3; ++k) {
      const double q = body->getJointPos(kActuated[k]), qd = body->getJointVel(kActuated[k]);
      const double lo = joint_low(k), hi = joint_high(k);
      j[2 * k] = static_cast<float>(2 * (q - 0.5 * (lo + hi)) / (hi - lo));
      j[2 * k + 1] = static_cast<float>(0.1 * qd);
      c.speeds[k] = j[2 * k + 1];
      if (std::abs(j[2 * k]) > kAtLimit) ++c.at_limit;
    }
    const btVector3 xy = body_xy_mean(floor_in_parts);
    const btTransform& torso = body->getLink(kTorso).m_cachedWorldTransform;
    c.z = torso.getOrigin().z();
    const btVector3 rpy = bullet::euler_from_quaternion(torso.getRotation());
    c.pitch = rpy.y();
    const double yaw = rpy.z();
    const double angle_to_target = std::atan2(kTargetY - xy.y(), kTargetX - xy.x()) - yaw;
    const btVector3 v = bullet::link_com_velocity(*body, kTorso);
    const double vx = std::cos(yaw) * v.x() + std::sin(yaw) * v.y();  // rotated by -yaw about z
    const double vy = -std::sin(yaw) * v.x() + std::cos(yaw) * v.y();
    const double more[8] = {c.z - initial_z, std::sin(angle_to_target), std::cos(angle_to_target), 0.3 * vx, 0.3 * vy,
                            0.3 * v.z(), rpy.x(), rpy.y()};
    for (int k = 0; k < 8; ++k) c.obs[k] = static_cast<float>(more[k]);
    for (int k = 0; k < 6; ++k) c.obs[8 + k] = j[k];
    c.obs[14] = foot_contact;
    for (auto& x : c.obs) x = std::clamp(x, static_cast<float>(-kObsClip), static_cast<float>(kObsClip));
    return c;
  }

  double calc_potential(bool floor_in_parts) const {
    const btVector3 xy = body_xy_mean(floor_in_parts);
    return -std::hypot(kTargetY - xy.y(), kTargetX - xy.x()) / kFrameTime;
  }
};

const std::vector<std::string>& Hopper::reward_terms() {
  static const std::vector<std::string> names = {"alive", "progress", "electricity", "joints_at_limit",
                                                 "feet_collision"};
  return names;
}

Hopper::Hopper(const HopperOptions& options) : impl_(std::make_unique<Impl>()), options_(options) {
  if (options.init_joints)
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite((*options.init_joints)[static_cast<size_t>(k)]))
        throw std::invalid_argument("hopper: init_joints must be finite");
  spec_.id = "hopper";
  spec_.observation_space = Space::box({15}, static_cast<float>(-kObsClip), static_cast<float>(kObsClip));
  spec_.action_space = Space::box({3}, -1.0f, 1.0f);
  spec_.max_episode_steps = options.max_episode_steps;
  spec_.reward_threshold = 2500.0;
  // pybullet_envs already scales every entry to about unit size.
  spec_.obs_mean = Vec(15, 0.0f);
  spec_.obs_std = Vec(15, 1.0f);
}

Hopper::~Hopper() = default;

Vec Hopper::do_reset() {
  Impl& m = *impl_;
  // restoreState(): root back to x = 0, z offset 0, pitch 0, all at rest.
  for (int i = 0; i < kNumLinks; ++i) {
    m.body->setJointPos(i, 0);
    m.body->setJointVel(i, 0);
  }
  for (int k = 0; k < 3; ++k) {
    const double q = options_.init_joints ? (*options_.init_joints)[static_cast<size_t>(k)]
                                          : rng().uniform(-kResetJointNoise, kResetJointNoise);
    m.body->setJointPos(kActuated[k], btScalar(q));
  }
  m.body->clearForcesAndTorques();
  bullet::update_kinematics(*m.body);
  m.world.forget_contacts();
  m.foot_contact = 0;
  m.initial_z = m.body->getLink(kTorso).m_cachedWorldTransform.getOrigin().z();
  Impl::Calc c = m.calc_state(kFloorInBodyXMean);
  const bool floor_now = kFloorInBodyXMean && !(kFirstPotentialWithoutFloor && !m.had_reset);
  m.potential = m.calc_potential(floor_now);
  m.had_reset = true;
  return c.obs;
}

StepResult Hopper::do_step(const Vec& a) {
  Impl& m = *impl_;
  for (int k = 0; k < 3; ++k)
    m.body->addJointTorque(kActuated[k], btScalar(kMaxTorque * std::clamp(static_cast<double>(a[k]), -1.0, 1.0)));
  m.world.world().stepSimulation(btScalar(kFrameTime), kSubsteps, btScalar(kFrameTime / kSubsteps));
  // No forward kinematics here (kStaleLinkPoses): the link frames stay where
  // Bullet computed them, at the start of the last substep, as getLinkState reads them.
  if (!kStaleLinkPoses) bullet::update_kinematics(*m.body);

  Impl::Calc c = m.calc_state(kFloorInBodyXMean);
  StepResult r;
  // Upstream tests alive_bonus(state[0] + initial_z, pitch): the clipped float32 observation.
  const double z = static_cast<double>(c.obs[0]) + m.initial_z;
  const double alive = z > kAliveZ && std::abs(c.pitch) < kAlivePitch ? 1.0 : -1.0;
  r.terminated = alive < 0;
  for (float x : c.obs)
    if (!std::isfinite(x)) r.terminated = true;
  const double old_potential = m.potential;
  m.potential = m.calc_potential(kFloorInBodyXMean);
  const double progress = m.potential - old_potential;
  const double feet_collision = 0.0;  // kFeetCollisionCostDisabled
  m.foot_contact = bullet::in_contact(m.world.world(), m.colliders[3], m.floor) ? 1.0f : 0.0f;
  if (!kStaleFootContact) c.obs[14] = m.foot_contact;
  float abs_power = 0, square = 0;
  for (int k = 0; k < 3; ++k) {
    const float ak = kElectricityUsesRawAction ? a[k] : std::clamp(a[k], -1.0f, 1.0f);
    abs_power += std::abs(ak * c.speeds[k]);
    square += ak * ak;
  }
  const double electricity = kElectricityCost * (abs_power / 3.0) + kStallTorqueCost * (square / 3.0);
  const double joints_at_limit = kJointsAtLimitCost * c.at_limit;
  r.obs = std::move(c.obs);
  r.reward = alive + progress + electricity + joints_at_limit + feet_collision;
  r.info = {{"alive", alive},
            {"progress", progress},
            {"electricity", electricity},
            {"joints_at_limit", joints_at_limit},
            {"feet_collision", feet_collision}};
  return r;
}

std::vector<double> Hopper::state() const {
  const btMultiBody& b = *impl_->body;
  std::vector<double> s;
  for (int i : {kSlideX, kSlideZ, kTorso, kThigh, kLeg, kFoot}) s.push_back(b.getJointPos(i));
  for (int i : {kSlideX, kSlideZ, kTorso, kThigh, kLeg, kFoot}) s.push_back(b.getJointVel(i));
  s.push_back(impl_->foot_contact);
  return s;
}

std::vector<double> Hopper::link_masses() const {
  std::vector<double> m;
  for (int i = kTorso; i <= kFoot; ++i) m.push_back(impl_->body->getLinkMass(i));
  return m;
}

std::vector<std::array<double, 3>> Hopper::link_inertias() const {
  std::vector<std::array<double, 3>> out;
  for (int i = kTorso; i <= kFoot; ++i) {
    const btVector3& v = impl_->body->getLinkInertia(i);
    out.push_back({v.x(), v.y(), v.z()});
  }
  return out;
}

nlohmann::json Hopper::save_dynamics() const {
  const Impl& m = *impl_;
  return {{"body", bullet::save_multibody(*m.body)},
          {"initial_z", m.initial_z},
          {"potential", m.potential},
          {"foot_contact", m.foot_contact},
          {"had_reset", m.had_reset}};
}

void Hopper::load_dynamics(const nlohmann::json& s) {
  Impl& m = *impl_;
  bullet::load_multibody(*m.body, s.at("body"));
  m.world.forget_contacts();
  m.initial_z = s.at("initial_z").get<double>();
  m.potential = s.at("potential").get<double>();
  m.foot_contact = s.at("foot_contact").get<float>();
  m.had_reset = s.at("had_reset").get<bool>();
}

cv::Mat Hopper::render() const {
  const int W = 480, H = 360;
  const double scale = 150.0;  // px per m
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(235, 242, 250));
  const btMultiBody& b = *impl_->body;
  const double cx = b.getLink(kTorso).m_cachedWorldTransform.getOrigin().x();  // the camera follows the torso
  const int ground = H - 40;
  auto px = [&](const btVector3& p) {
    return cv::Point(static_cast<int>(std::lround(W / 2.0 + (p.x() - cx) * scale)),
                     static_cast<int>(std::lround(ground - p.z() * scale)));
  };
  cv::rectangle(img, cv::Rect(0, ground, W, H - ground), cv::Scalar(120, 160, 110), cv::FILLED);
  // Ground ticks every 0.5 m show the motion when the camera follows.
  for (double x = std::floor((cx - 2) * 2) / 2; x < cx + 2; x += 0.5) {
    const cv::Point p = px(btVector3(btScalar(x), 0, 0));
    cv::line(img, p, {p.x, p.y + 8}, cv::Scalar(60, 90, 60), 2);
  }
  const cv::Scalar colours[4] = {{200, 90, 60}, {220, 150, 60}, {90, 160, 210}, {80, 80, 200}};
  for (int k = 0; k < 4; ++k) {
    const Capsule& g = kGeoms[k];
    const btVector3 com = midpoint(g);
    const btTransform& t = b.getLink(kTorso + k).m_cachedWorldTransform;
    const int thickness = std::max(1, static_cast<int>(std::lround(2 * g.radius * scale)));
    cv::line(img, px(t * (g.from - com)), px(t * (g.to - com)), colours[k], thickness, cv::LINE_AA);
  }
  char text[96];
  std::snprintf(text, sizeof text, "hopper  x %.2f m  t %lld", cx, static_cast<long long>(elapsed_steps()));
  cv::putText(img, text, {10, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(40, 40, 40), 1, cv::LINE_AA);
  return img;
}

}  // namespace mvrl
