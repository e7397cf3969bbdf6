#include "envs/bullet/racecar.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <opencv2/imgproc.hpp>

#include "envs/bullet/racecar_model.h"

namespace mvrl {

namespace {

using bullet::RacecarWorld;

// Discrete(9) -> (speed, steering), racecarGymEnv.
constexpr float kDiscreteSpeed[9] = {-1, -1, -1, 0, 0, 0, 1, 1, 1};
constexpr float kDiscreteSteer[9] = {-0.6f, 0, 0.6f, -0.6f, 0, 0.6f, -0.6f, 0, 0.6f};

// The chassis plate's extent in its COM frame (for drawing only).
constexpr double kDrawRear = -0.04 - RacecarWorld::kComAhead, kDrawFront = 0.365 - RacecarWorld::kComAhead;
constexpr double kDrawHalfWidth = 0.1;

}  // namespace

struct Racecar::Impl {
  // Rebuilt on every reset, as racecarGymEnv's resetSimulation rebuilds the
  // whole scene: no broadphase, manifold or solver history carries over.
  std::unique_ptr<RacecarWorld> sim;
  int counter = 0;

  Vec observe() const {
    const btVector3 p = sim->chassis_pose().inverse() * sim->ball().getBasePos();
    return {static_cast<float>(p.x()), static_cast<float>(p.y())};
  }
};

Racecar::Racecar(const RacecarOptions& options) : impl_(std::make_unique<Impl>()), options_(options) {
  if (options.ball && (!std::isfinite((*options.ball)[0]) || !std::isfinite((*options.ball)[1])))
    throw std::invalid_argument("racecar: ball position must be finite");
  if (options.solver_iterations < 1)
    throw std::invalid_argument("racecar: solver_iterations must be at least 1, got " +
                                std::to_string(options.solver_iterations));
  impl_->sim = std::make_unique<RacecarWorld>(0.0, 6.0, options.solver_iterations);
  spec_.id = options.discrete ? "racecar-discrete" : "racecar";
  spec_.observation_space = Space::box({2}, -1000.0f, 1000.0f);
  spec_.action_space = options.discrete ? Space::discrete(9) : Space::box({2}, -1.0f, 1.0f);
  spec_.max_episode_steps = options.max_episode_steps;
  spec_.reward_threshold = 5.0;
  // Measured by mvrl_obs_stats (docs/normalisation.md): 300 random-action
  // episodes and 300 of a trained MV-MF policy (racecar_mvmf.json, seed 0,
  // 131,072 interactions, return -48.7) acting in the original view.
  spec_.set_observation_stats({-0.04553f, 0.01706f}, {4.338f, 4.311f}, {-0.1554f, 0.2163f}, {3.013f, 2.126f});
}

Racecar::~Racecar() = default;

Vec Racecar::do_reset() {
  Impl& m = *impl_;
  double x, y;
  if (options_.ball) {
    x = (*options_.ball)[0];
    y = (*options_.ball)[1];
  } else {
    const double dist = kBallMinDistance + (kBallMaxDistance - kBallMinDistance) * rng().uniform();
    const double ang = kUpstreamTwoPi * rng().uniform();
    x = dist * std::sin(ang);
    y = dist * std::cos(ang);
  }
  m.sim = std::make_unique<RacecarWorld>(x, y, options_.solver_iterations);
  for (int i = 0; i < kSettleSteps; ++i) m.sim->step();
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
  m.sim->apply_action(speed, steering);
  const int64_t sweeps_before = m.sim->solver_sweeps();
  int physics_steps = 0;
  for (int i = 0; i < kActionRepeat; ++i) {
    m.sim->step();
    ++physics_steps;
    if (m.counter > kSubstepLimit) break;
    ++m.counter;
  }
  StepResult r;
  r.obs = m.observe();
  // Upstream: -getClosestPoints(car, ball, 10000)[0] distance, the chassis base
  // against the ball; kNoPointsReward only when nothing is within 10 km.
  const double d = m.sim->chassis_ball_distance();
  r.reward = std::isfinite(d) ? -d : kNoPointsReward;
  // The substep counter is upstream's only end of an episode; it reports done.
  r.terminated = m.counter > kSubstepLimit;
  // solver_sweeps: the constraint solver's sweeps per physics step as Bullet
  // counts them (up to solver_iterations + 2; where the time goes, docs/benchmarks.md).
  r.info = {{"distance", d},
            {"solver_sweeps", static_cast<double>(m.sim->solver_sweeps() - sweeps_before) / physics_steps}};
  return r;
}

double Racecar::ball_distance() const { return impl_->sim->chassis_ball_distance(); }

std::vector<std::array<double, 4>> Racecar::link_inertias() const {
  const btMultiBody& car = impl_->sim->car();
  std::vector<std::array<double, 4>> out;
  const btVector3& base = car.getBaseInertia();
  out.push_back({car.getBaseMass(), base.x(), base.y(), base.z()});
  for (int i = 0; i < car.getNumLinks(); ++i) {
    const btVector3& v = car.getLinkInertia(i);
    out.push_back({car.getLinkMass(i), v.x(), v.y(), v.z()});
  }
  return out;
}

std::vector<double> Racecar::state() const {
  const btMultiBody& car = impl_->sim->car();
  const btMultiBody& ball = impl_->sim->ball();
  const btVector3 p = car.getBasePos(), v = car.getBaseVel(), w = car.getBaseOmega();
  const btVector3 rpy = bullet::euler_from_quaternion(car.getWorldToBaseRot().inverse());
  const btVector3 b = ball.getBasePos(), bv = ball.getBaseVel();
  return {p.x(), p.y(), p.z(), rpy.z(), v.x(), v.y(), w.z(), car.getJointPos(RacecarWorld::kLeftHinge),
          car.getJointPos(RacecarWorld::kRightHinge), b.x(), b.y(), b.z(), bv.x(), bv.y(),
          static_cast<double>(impl_->counter)};
}

nlohmann::json Racecar::save_dynamics() const {
  const Impl& m = *impl_;
  return {{"car", bullet::save_multibody(m.sim->car())},
          {"ball", bullet::save_multibody(m.sim->ball())},
          {"counter", m.counter}};
}

void Racecar::load_dynamics(const nlohmann::json& s) {
  Impl& m = *impl_;
  bullet::load_multibody(m.sim->car(), s.at("car"));
  bullet::load_multibody(m.sim->ball(), s.at("ball"));
  m.sim->world().forget_contacts();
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
  const RacecarWorld& sim = *impl_->sim;
  const btVector3 b = sim.ball().getBasePos();
  cv::circle(img, px(b.x(), b.y()), static_cast<int>(RacecarWorld::kBallRadius * scale), cv::Scalar(220, 80, 60),
             cv::FILLED, cv::LINE_AA);
  const btTransform t = sim.chassis_pose();
  std::vector<cv::Point> box;
  for (auto [x, y] : {std::pair{kDrawFront, kDrawHalfWidth}, {kDrawFront, -kDrawHalfWidth},
                      {kDrawRear, -kDrawHalfWidth}, {kDrawRear, kDrawHalfWidth}}) {
    const btVector3 c = t * btVector3(btScalar(x), btScalar(y), 0);
    box.push_back(px(c.x(), c.y()));
  }
  cv::fillConvexPoly(img, box, cv::Scalar(40, 90, 200), cv::LINE_AA);
  const btVector3 nose = t * btVector3(btScalar(kDrawFront + 0.3), 0, 0), centre = t.getOrigin();
  cv::line(img, px(centre.x(), centre.y()), px(nose.x(), nose.y()), cv::Scalar(20, 20, 20), 2, cv::LINE_AA);
  char text[96];
  std::snprintf(text, sizeof text, "racecar  distance %.2f m  t %lld", ball_distance(),
                static_cast<long long>(elapsed_steps()));
  cv::putText(img, text, {10, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(40, 40, 40), 1, cv::LINE_AA);
  return img;
}

}  // namespace mvrl
