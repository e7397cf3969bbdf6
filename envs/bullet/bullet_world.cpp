#include "envs/bullet/bullet_world.h"

#include <cmath>
#include <mutex>
#include <stdexcept>

extern btScalar gDbvtMargin;  // Bullet's global AABB padding of the dynamic tree

namespace mvrl::bullet {

World::World(double gravity_z, int solver_iterations, bool deterministic_pairs) {
  // PyBullet zeroes this global at world creation; every env does the same, once.
  static std::once_flag margin_once;
  std::call_once(margin_once, [] { gDbvtMargin = btScalar(0); });
  config_ = std::make_unique<btDefaultCollisionConfiguration>();
  dispatcher_ = std::make_unique<btCollisionDispatcher>(config_.get());
  broadphase_ = std::make_unique<btDbvtBroadphase>();
  solver_ = std::make_unique<btMultiBodyConstraintSolver>();
  world_ = std::make_unique<btMultiBodyDynamicsWorld>(dispatcher_.get(), broadphase_.get(), solver_.get(),
                                                      config_.get());
  world_->setForceUpdateAllAabbs(false);
  world_->setGravity(btVector3(0, 0, btScalar(gravity_z)));
  btContactSolverInfo& info = world_->getSolverInfo();
  info.m_erp2 = 0.08;  // contact ERP; the Hopper's scene raises it to 0.9
  info.m_frictionERP = 0.2;
  info.m_linearSlop = 0.00001;
  info.m_numIterations = solver_iterations;
  info.m_minimumSolverBatchSize = 0;
  info.m_warmstartingFactor = 0.1;
  info.m_leastSquaresResidualThreshold = 1e-7;
  world_->getDispatchInfo().m_deterministicOverlappingPairs = deterministic_pairs;
}

World::~World() {
  // The world unregisters its collision objects, so it goes before them.
  for (int i = world_->getNumMultiBodyConstraints() - 1; i >= 0; --i)
    world_->removeMultiBodyConstraint(world_->getMultiBodyConstraint(i));
  for (int i = world_->getNumMultibodies() - 1; i >= 0; --i) world_->removeMultiBody(world_->getMultiBody(i));
  for (int i = world_->getNumCollisionObjects() - 1; i >= 0; --i)
    world_->removeCollisionObject(world_->getCollisionObjectArray()[i]);
  world_.reset();
  owned_.clear();
}

btCollisionObject* World::add_ground_plane(double friction, double restitution, double margin, int group, int mask) {
  auto* shape = own(std::make_unique<btStaticPlaneShape>(btVector3(0, 0, 1), btScalar(0)));
  shape->setMargin(btScalar(margin));
  auto* floor = own(std::make_unique<btCollisionObject>());
  floor->setCollisionShape(shape);
  floor->setFriction(btScalar(friction));
  floor->setRestitution(btScalar(restitution));
  world_->addCollisionObject(floor, group, mask);
  return floor;
}

btMultiBodyLinkCollider* World::add_link_collider(btMultiBody* body, int link, std::unique_ptr<btCollisionShape> shape,
                                                  double friction, double restitution, int group, int mask) {
  auto* col = own(std::make_unique<btMultiBodyLinkCollider>(body, link));
  col->setCollisionShape(own(std::move(shape)));
  col->setFriction(btScalar(friction));
  col->setRestitution(btScalar(restitution));
  world_->addCollisionObject(col, group, mask);
  if (link < 0)
    body->setBaseCollider(col);
  else
    body->getLink(link).m_collider = col;
  return col;
}

void World::forget_contacts() {
  btOverlappingPairCache* cache = broadphase_->getOverlappingPairCache();
  btCollisionObjectArray& objects = world_->getCollisionObjectArray();
  for (int i = 0; i < objects.size(); ++i)
    if (objects[i]->getBroadphaseHandle()) cache->cleanProxyFromPairs(objects[i]->getBroadphaseHandle(), dispatcher_.get());
}

void update_kinematics(btMultiBody& body) {
  btAlignedObjectArray<btQuaternion> world_to_local;
  btAlignedObjectArray<btVector3> local_origin;
  body.forwardKinematics(world_to_local, local_origin);
  body.updateCollisionObjectWorldTransforms(world_to_local, local_origin);
}

namespace {
nlohmann::json vec3(const btVector3& v) { return {v.x(), v.y(), v.z()}; }
btVector3 vec3(const nlohmann::json& j) {
  const auto v = j.get<std::vector<double>>();
  if (v.size() != 3) throw std::invalid_argument("bullet: saved vector must have 3 values");
  return btVector3(btScalar(v[0]), btScalar(v[1]), btScalar(v[2]));
}
}  // namespace

nlohmann::json save_multibody(const btMultiBody& body) {
  const btQuaternion r = body.getWorldToBaseRot();
  nlohmann::json q = nlohmann::json::array(), qd = nlohmann::json::array();
  for (int i = 0; i < body.getNumLinks(); ++i) {
    const btMultibodyLink& link = body.getLink(i);
    for (int k = 0; k < link.m_posVarCount; ++k) q.push_back(body.getJointPosMultiDof(i)[k]);
    for (int k = 0; k < link.m_dofCount; ++k) qd.push_back(body.getJointVelMultiDof(i)[k]);
  }
  return {{"base_pos", vec3(body.getBasePos())},
          {"world_to_base", {r.x(), r.y(), r.z(), r.w()}},
          {"base_vel", vec3(body.getBaseVel())},
          {"base_omega", vec3(body.getBaseOmega())},
          {"q", q},
          {"qd", qd}};
}

void load_multibody(btMultiBody& body, const nlohmann::json& s) {
  const auto r = s.at("world_to_base").get<std::vector<double>>();
  const auto q = s.at("q").get<std::vector<double>>();
  const auto qd = s.at("qd").get<std::vector<double>>();
  size_t nq = 0, nqd = 0;
  for (int i = 0; i < body.getNumLinks(); ++i) {
    nq += static_cast<size_t>(body.getLink(i).m_posVarCount);
    nqd += static_cast<size_t>(body.getLink(i).m_dofCount);
  }
  if (r.size() != 4 || q.size() != nq || qd.size() != nqd)
    throw std::invalid_argument("bullet: saved multibody state has the wrong number of coordinates");
  body.setBasePos(vec3(s.at("base_pos")));
  body.setWorldToBaseRot(btQuaternion(btScalar(r[0]), btScalar(r[1]), btScalar(r[2]), btScalar(r[3])));
  body.setBaseVel(vec3(s.at("base_vel")));
  body.setBaseOmega(vec3(s.at("base_omega")));
  size_t a = 0, b = 0;
  for (int i = 0; i < body.getNumLinks(); ++i) {
    const btMultibodyLink& link = body.getLink(i);
    btScalar pos[7] = {}, vel[6] = {};
    for (int k = 0; k < link.m_posVarCount; ++k) pos[k] = btScalar(q[a++]);
    for (int k = 0; k < link.m_dofCount; ++k) vel[k] = btScalar(qd[b++]);
    if (link.m_posVarCount > 0) body.setJointPosMultiDof(i, pos);
    if (link.m_dofCount > 0) body.setJointVelMultiDof(i, vel);
  }
  body.clearForcesAndTorques();
  update_kinematics(body);
}

btVector3 link_com_velocity(const btMultiBody& body, int link) {
  const int n = body.getNumLinks();
  btAlignedObjectArray<btVector3> omega, vel;
  omega.resize(n + 1);
  vel.resize(n + 1);
  body.compTreeLinkVelocities(&omega[0], &vel[0]);
  // Local frame -> world: the link's world rotation (frames are at the COM in btMultiBody).
  return quatRotate(body.getLink(link).m_cachedWorldTransform.getRotation(), vel[link + 1]);
}

btVector3 euler_from_quaternion(const btQuaternion& q) {
  const double x = q.x(), y = q.y(), z = q.z(), w = q.w();
  const double sarg = -2 * (x * z - w * y);
  const double pitch = sarg <= -1.0 ? -0.5 * M_PI : (sarg >= 1.0 ? 0.5 * M_PI : std::asin(sarg));
  const double roll = std::atan2(2 * (y * z + w * x), w * w - x * x - y * y + z * z);
  const double yaw = std::atan2(2 * (x * y + w * z), w * w + x * x - y * y - z * z);
  return btVector3(btScalar(roll), btScalar(pitch), btScalar(yaw));
}

bool in_contact(btCollisionWorld& world, const btCollisionObject* a, const btCollisionObject* b) {
  btDispatcher* d = world.getDispatcher();
  for (int i = 0; i < d->getNumManifolds(); ++i) {
    const btPersistentManifold* m = d->getManifoldByIndexInternal(i);
    if (m->getNumContacts() == 0) continue;
    if ((m->getBody0() == a && m->getBody1() == b) || (m->getBody0() == b && m->getBody1() == a)) return true;
  }
  return false;
}

}  // namespace mvrl::bullet
