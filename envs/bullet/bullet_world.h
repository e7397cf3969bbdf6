// The pieces of a PyBullet physics server that the Bullet envs share: a
// Featherstone multibody world with PyBullet's solver defaults, and saving /
// restoring a multibody's coordinates. Private to envs/bullet/*.cpp (it pulls
// in Bullet, compiled with BT_USE_DOUBLE_PRECISION as PyBullet is).
#pragma once

#include <memory>
#include <vector>

#include <btBulletDynamicsCommon.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>

#include <nlohmann/json.hpp>

namespace mvrl::bullet {

// Collision groups: robots collide with the ground and props, never with themselves
// (PyBullet's SELF_COLLISION_EXCLUDE_ALL_PARENTS on a chain amounts to that).
constexpr int kGroupStatic = 1, kGroupRobot = 2, kGroupProp = 4;

class World {
 public:
  // PyBullet's physics-server defaults (PhysicsServerCommandProcessor::createEmptyDynamicsWorld)
  // with the env's gravity and solver iterations on top. deterministic_pairs:
  // setPhysicsEngineParameter(deterministicOverlappingPairs=1), which the
  // locomotion envs set and racecarGymEnv does not.
  World(double gravity_z, int solver_iterations, bool deterministic_pairs = true);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  btMultiBodyDynamicsWorld& world() { return *world_; }
  const btMultiBodyDynamicsWorld& world() const { return *world_; }

  // An infinite static plane z = 0 ("floor").
  btCollisionObject* add_ground_plane(double friction, double restitution, double margin, int group = kGroupStatic,
                                      int mask = kGroupRobot | kGroupProp);
  btMultiBodyLinkCollider* add_link_collider(btMultiBody* body, int link, std::unique_ptr<btCollisionShape> shape,
                                             double friction, double restitution = 0.0, int group = kGroupRobot,
                                             int mask = kGroupStatic | kGroupProp);

  // Drops every cached contact point (and with it the solver's warm-start
  // impulses), so that what follows a reset or a restore does not depend on
  // the history before it.
  void forget_contacts();

  // Keeps ownership of objects the world points at.
  template <class T>
  T* own(std::unique_ptr<T> p) {
    T* raw = p.get();
    owned_.push_back(std::unique_ptr<Owned>(new Holder<T>(std::move(p))));
    return raw;
  }

 private:
  struct Owned {
    virtual ~Owned() = default;
  };
  template <class T>
  struct Holder : Owned {
    explicit Holder(std::unique_ptr<T> p) : ptr(std::move(p)) {}
    std::unique_ptr<T> ptr;
  };

  std::unique_ptr<btDefaultCollisionConfiguration> config_;
  std::unique_ptr<btCollisionDispatcher> dispatcher_;
  std::unique_ptr<btDbvtBroadphase> broadphase_;
  std::unique_ptr<btMultiBodyConstraintSolver> solver_;
  std::unique_ptr<btMultiBodyDynamicsWorld> world_;
  std::vector<std::unique_ptr<Owned>> owned_;  // destroyed after the world is torn down (see ~World)
};

// Recomputes the link frames and collider transforms after coordinates were set.
void update_kinematics(btMultiBody& body);

// Base pose and velocity plus every joint coordinate and speed.
nlohmann::json save_multibody(const btMultiBody& body);
void load_multibody(btMultiBody& body, const nlohmann::json& s);

// World-frame linear velocity of a link's centre of mass.
btVector3 link_com_velocity(const btMultiBody& body, int link);

// PyBullet's getEulerFromQuaternion (roll, pitch, yaw; pitch in [-pi/2, pi/2]).
btVector3 euler_from_quaternion(const btQuaternion& q);

// True when a contact manifold between the two objects holds at least one point
// (PyBullet's getContactPoints returns every manifold point).
bool in_contact(btCollisionWorld& world, const btCollisionObject* a, const btCollisionObject* b);

}  // namespace mvrl::bullet
