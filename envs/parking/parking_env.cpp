#include "envs/parking/parking_env.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace mvrl {

namespace {

constexpr double kPi = 3.14159265358979323846;

// highway-env's utils.wrap_to_pi.
double wrap_to_pi(double x) { return std::fmod(std::fmod(x + kPi, 2 * kPi) + 2 * kPi, 2 * kPi) - kPi; }

std::pair<double, double> project(const std::array<std::array<double, 2>, 5>& poly, const std::array<double, 2>& n) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& p : poly) {
    const double d = p[0] * n[0] + p[1] * n[1];
    lo = std::min(lo, d);
    hi = std::max(hi, d);
  }
  return {lo, hi};
}

double interval_distance(double min_a, double max_a, double min_b, double max_b) {
  return min_a < min_b ? min_b - max_a : min_a - max_b;
}

}  // namespace

std::array<std::array<double, 2>, 5> ParkingBox::polygon() const {
  const double c = std::cos(heading), s = std::sin(heading);
  const double l = length / 2, w = width / 2;
  const double corners[4][2] = {{-l, -w}, {-l, w}, {l, w}, {l, -w}};
  std::array<std::array<double, 2>, 5> p{};
  for (int i = 0; i < 4; ++i)
    p[static_cast<size_t>(i)] = {c * corners[i][0] - s * corners[i][1] + x, s * corners[i][0] + c * corners[i][1] + y};
  p[4] = p[0];
  return p;
}

double ParkingBox::diagonal() const { return std::sqrt(length * length + width * width); }

SatResult sat_collision(const ParkingBox& a_box, const ParkingBox& b_box, std::array<double, 2> disp_a,
                        std::array<double, 2> disp_b) {
  const auto a = a_box.polygon(), b = b_box.polygon();
  SatResult r;
  r.intersecting = r.will_intersect = true;
  double min_distance = std::numeric_limits<double>::infinity();
  std::optional<std::array<double, 2>> axis;
  // The centre difference, from the 4 corners (the closing vertex excluded).
  double dx = 0, dy = 0;
  for (int i = 0; i < 4; ++i) {
    dx += (a[static_cast<size_t>(i)][0] - b[static_cast<size_t>(i)][0]) / 4;
    dy += (a[static_cast<size_t>(i)][1] - b[static_cast<size_t>(i)][1]) / 4;
  }
  const std::array<double, 2> rel{disp_a[0] - disp_b[0], disp_a[1] - disp_b[1]};
  for (const auto* poly : {&a, &b}) {
    for (size_t i = 0; i + 1 < poly->size(); ++i) {
      const auto& p1 = (*poly)[i];
      const auto& p2 = (*poly)[i + 1];
      std::array<double, 2> n{-p2[1] + p1[1], p2[0] - p1[0]};
      const double len = std::hypot(n[0], n[1]);
      n = {n[0] / len, n[1] / len};
      auto [min_a, max_a] = project(a, n);
      const auto [min_b, max_b] = project(b, n);
      if (interval_distance(min_a, max_a, min_b, max_b) > 0) r.intersecting = false;
      const double v = n[0] * rel[0] + n[1] * rel[1];
      if (v < 0) min_a += v;
      else max_a += v;
      const double distance = interval_distance(min_a, max_a, min_b, max_b);
      if (distance > 0) r.will_intersect = false;
      if (!r.intersecting && !r.will_intersect) break;
      if (std::abs(distance) < min_distance) {
        min_distance = std::abs(distance);
        axis = dx * n[0] + dy * n[1] > 0 ? n : std::array<double, 2>{-n[0], -n[1]};
      }
    }
  }
  if (axis) r.translation = {min_distance * (*axis)[0], min_distance * (*axis)[1]};
  return r;
}

ParkingEnv::ParkingEnv(const ParkingOptions& o) : options_(o) {
  if (o.layout != "current" && o.layout != "2019")
    throw std::invalid_argument("parking: layout must be \"current\" or \"2019\", got \"" + o.layout + "\"");
  const bool current = o.layout == "current";
  spec_.id = current ? "parking-v0" : "parking-v0-2019";
  // Spot columns: highway-env's x = (k + 1 - spots // 2) * 4 - 2 (14 spots:
  // -26 ... 26); the 2019 code had x = (k - spots // 2) * 4 - 2 (15 spots: -30 ... 26).
  const int columns = current ? 14 : 15;
  const int offset = current ? 1 : 0;
  // Upper row first: highway-env enumerates every "a"->"b" lane before the "b"->"c" ones.
  for (int row = 0; row < 2; ++row)
    for (int k = 0; k < columns; ++k) {
      const double x = (k + offset - columns / 2) * 4.0 - 2.0;
      spots_.push_back(row == 0 ? Spot{x, 14.0, kPi / 2, 10.0} : Spot{x, -14.0, -kPi / 2, -10.0});
    }
  if (current) {
    // 4 walls, 1 m thick, enclosing x in [-35, 35], y in [-21, 21].
    for (double y : {-21.0, 21.0}) walls_.push_back({0.0, y, 0.0, 70.0, 1.0});
    for (double x : {-35.0, 35.0}) walls_.push_back({x, 0.0, kPi / 2, 42.0, 1.0});
  }
  goal_from_all_ = o.goal_from_all_spots.value_or(!current);
  const std::string dynamics = o.dynamics.value_or(o.layout);
  if (dynamics != "current" && dynamics != "2019")
    throw std::invalid_argument("parking: dynamics must be \"current\" or \"2019\", got \"" + dynamics + "\"");
  if (dynamics == "2019" && current)
    throw std::invalid_argument("parking: dynamics \"2019\" exists only on the 2019 layout (that version had no walls)");
  dynamics_2019_ = dynamics == "2019";
  // Current: time += 0.2 s per step until 100 s (500 steps, in the same double
  // arithmetic); 2019: the duration counted steps.
  time_step_ = current ? 0.2 : 1.0;
  duration_ = 100.0;
  if (o.max_episode_steps > 0) {
    spec_.max_episode_steps = o.max_episode_steps;
    duration_ = std::numeric_limits<double>::infinity();
  } else {
    spec_.max_episode_steps = current ? 500 : 100;
  }
  const float big = kInf;
  const Vec lo{-big, -big, -big, -big, -1.0f, -1.0f}, hi{big, big, big, big, 1.0f, 1.0f};
  Vec low, high;
  for (int part = 0; part < 3; ++part) {
    low.insert(low.end(), lo.begin(), lo.end());
    high.insert(high.end(), hi.begin(), hi.end());
  }
  spec_.observation_space = Space::box({18}, low, high);
  spec_.action_space = Space::box({2}, -1.0f, 1.0f);
  spec_.reward_threshold = 0.0;  // success rate is the measure
  // Measured on the 2019 layout with the 2019 equations (mvrl_obs_stats
  // --policy-run <parking_ddpg_original.json run>/ddpg-her/seed_0 --episodes
  // 100; docs/normalisation.md): random actions, then the trained DDPG+HER
  // policy; views normalise with their mixture. The current layout uses the
  // same (not measured there). Observation, achieved goal, desired goal.
  spec_.set_observation_stats({0.02742f, -0.00968f, 0.06498f, -0.04743f, -0.02944f, 0.02745f, 0.02742f, -0.00968f, 0.06498f, -0.04743f, -0.02944f, 0.02745f, -0.01731f, 0.01598f, 0.0f, 0.0f, 0.0f, 0.1142f},
                              {0.2189f, 0.2054f, 0.5733f, 0.5671f, 0.7031f, 0.71f, 0.2189f, 0.2054f, 0.5733f, 0.5671f, 0.7031f, 0.71f, 0.1632f, 0.1391f, 0.0f, 0.0f, 0.0f, 0.9935f},
                              {-0.0186f, 0.002381f, -0.08676f, 0.05646f, -0.006972f, 0.06126f, -0.0186f, 0.002381f, -0.08676f, 0.05646f, -0.006972f, 0.06126f, -0.02995f, 0.009779f, 0.0f, 0.0f, 0.0f, 0.06985f},
                              {0.136f, 0.08811f, 0.8655f, 0.8848f, 0.6238f, 0.7794f, 0.136f, 0.08811f, 0.8655f, 0.8848f, 0.6238f, 0.7794f, 0.1802f, 0.1397f, 0.0f, 0.0f, 0.0f, 0.9977f});
}

std::vector<double> ParkingEnv::state() const {
  const Spot& g = spots_[static_cast<size_t>(goal_spot_)];
  return {ego_.x, ego_.y, ego_.heading, ego_.speed, ego_.crashed ? 1.0 : 0.0, g.x, g.y, g.heading};
}

int ParkingEnv::closest_spot(double x, double y, double heading) const {
  // StraightLane.distance_with_heading: |lateral| + longitudinal overshoot + |heading error|.
  int best = 0;
  double best_d = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < spots_.size(); ++i) {
    const Spot& s = spots_[i];
    const double dir_y = s.heading > 0 ? 1.0 : -1.0;  // the lane runs along +-y
    const double lon = (y - s.start_y) * dir_y;
    const double lat = -(x - s.x) * dir_y;  // (cos h, sin h) rotated by +90 degrees
    const double d = std::abs(lat) + std::max(lon - 8.0, 0.0) + std::max(-lon, 0.0) +
                     std::abs(wrap_to_pi(heading - s.heading));
    if (d < best_d) {
      best_d = d;
      best = static_cast<int>(i);
    }
  }
  return best;
}

void ParkingEnv::set_vehicle(const VehicleState& v) { ego_ = v; }

void ParkingEnv::set_goal_spot(int spot) {
  if (spot < 0 || spot >= static_cast<int>(spots_.size()))
    throw std::invalid_argument("parking: goal spot " + std::to_string(spot) + " does not exist");
  goal_spot_ = spot;
}

std::array<double, 6> ParkingEnv::achieved_features() const {
  const double c = std::cos(ego_.heading), s = std::sin(ego_.heading);
  const std::array<double, 6> f{ego_.x, ego_.y, ego_.speed * c, ego_.speed * s, c, s};
  std::array<double, 6> out{};
  for (size_t i = 0; i < 6; ++i) out[i] = f[i] / kScales[i];
  return out;
}

std::array<double, 6> ParkingEnv::desired_features() const {
  const Spot& g = spots_[static_cast<size_t>(goal_spot_)];
  const std::array<double, 6> f{g.x, g.y, 0.0, 0.0, std::cos(g.heading), std::sin(g.heading)};
  std::array<double, 6> out{};
  for (size_t i = 0; i < 6; ++i) out[i] = f[i] / kScales[i];
  return out;
}

double ParkingEnv::goal_reward(const std::array<double, 6>& a, const std::array<double, 6>& d) {
  double l1 = 0;
  for (size_t i = 0; i < 6; ++i) l1 += kWeights[i] * std::abs(a[i] - d[i]);
  return -std::pow(l1, kRewardP);
}

torch::Tensor ParkingEnv::compute_reward(const torch::Tensor& achieved, const torch::Tensor& desired) const {
  if (achieved.dim() != 2 || achieved.size(1) != 6 || !achieved.sizes().equals(desired.sizes()))
    throw std::invalid_argument("parking compute_reward: expected achieved and desired shaped [B, 6], got " +
                                c10::str(achieved.sizes()) + " and " + c10::str(desired.sizes()));
  const auto w = torch::tensor(std::vector<double>(kWeights.begin(), kWeights.end()), achieved.options());
  return -torch::pow(((achieved - desired).abs() * w).sum(1), kRewardP);
}

torch::Tensor ParkingEnv::is_success(const torch::Tensor& achieved, const torch::Tensor& desired) const {
  return compute_reward(achieved, desired) > -kSuccessReward;
}

Vec ParkingEnv::observe() const {
  const auto a = achieved_features(), d = desired_features();
  Vec o;
  o.reserve(18);
  for (int part = 0; part < 2; ++part)
    for (double x : a) o.push_back(static_cast<float>(x));
  for (double x : d) o.push_back(static_cast<float>(x));
  return o;
}

Vec ParkingEnv::do_reset() {
  ego_ = VehicleState{};
  ego_.heading = 2 * kPi * rng().uniform();
  const int start = closest_spot(ego_.x, ego_.y, ego_.heading);
  const int n = static_cast<int>(spots_.size());
  if (goal_from_all_) {
    goal_spot_ = static_cast<int>(rng().integer(n));
  } else {
    // Uniform over the other spots (np_random.choice over the list without the start lane).
    const int pick = static_cast<int>(rng().integer(n - 1));
    goal_spot_ = pick < start ? pick : pick + 1;
  }
  time_ = 0;
  return observe();
}

void ParkingEnv::frame(double& acceleration, double& steering) {
  // Vehicle.clip_actions modifies the held action in place, as here.
  if (ego_.crashed) {
    steering = 0;
    acceleration = -1.0 * ego_.speed;
  }
  if (ego_.speed > kMaxSpeed) acceleration = std::min(acceleration, kMaxSpeed - ego_.speed);
  else if (ego_.speed < kMinSpeed) acceleration = std::max(acceleration, kMinSpeed - ego_.speed);
  // Vehicle.step: kinematic bicycle with slip angle, from the values at the start of the frame.
  const double beta = std::atan(0.5 * std::tan(steering));
  ego_.x += ego_.speed * std::cos(ego_.heading + beta) * kDt;
  ego_.y += ego_.speed * std::sin(ego_.heading + beta) * kDt;
  if (ego_.impact) {
    ego_.x += (*ego_.impact)[0];
    ego_.y += (*ego_.impact)[1];
    ego_.crashed = true;
    ego_.impact.reset();
  }
  ego_.heading += ego_.speed * std::sin(beta) / (kLength / 2) * kDt;
  ego_.speed += acceleration * kDt;
  // Road.step: the vehicle against every road object (the walls; the goal
  // landmark is not solid and only sets a "hit" flag nothing reads).
  const ParkingBox car{ego_.x, ego_.y, ego_.heading, kLength, kWidth};
  const std::array<double, 2> disp{ego_.speed * std::cos(ego_.heading) * kDt,
                                   ego_.speed * std::sin(ego_.heading) * kDt};
  for (const auto& wall : walls_) {
    if (std::hypot(wall.x - ego_.x, wall.y - ego_.y) > (car.diagonal() + wall.diagonal()) / 2 + ego_.speed * kDt)
      continue;
    const SatResult c = sat_collision(car, wall, disp, {0.0, 0.0});
    if (c.will_intersect) ego_.impact = c.translation;
    if (c.intersecting) ego_.crashed = true;
  }
}

void ParkingEnv::frame_2019(double& acceleration, double& steering) {
  // highway-env 7eb0d2bc Vehicle.step, term by term in its order of operations.
  if (ego_.crashed) {  // unreachable without walls, kept as the source has it
    steering = 0;
    acceleration = -1.0 * ego_.speed;
  }
  if (ego_.speed > kMaxSpeed) acceleration = std::min(acceleration, 1.0 * (kMaxSpeed - ego_.speed));
  else if (ego_.speed < -kMaxSpeed) acceleration = std::max(acceleration, 1.0 * (kMaxSpeed - ego_.speed));  // sic: 40 - v
  ego_.x += ego_.speed * std::cos(ego_.heading) * kDt;
  ego_.y += ego_.speed * std::sin(ego_.heading) * kDt;
  ego_.heading += ego_.speed * std::tan(steering) / kLength * kDt;
  ego_.speed += acceleration * kDt;
}

StepResult ParkingEnv::do_step(const Vec& action) {
  // Mapped linearly to [-5, 5] m/s^2 and [-pi/4, pi/4]; clipped to Box(-1, 1)
  // first except with the 2019 equations (that env passed the action on as given).
  const double lo = dynamics_2019_ ? -kInf : -1.0, hi = dynamics_2019_ ? kInf : 1.0;
  double acceleration = std::clamp(static_cast<double>(action[0]), lo, hi) * kMaxAccel;
  double steering = std::clamp(static_cast<double>(action[1]), lo, hi) * kMaxSteer;
  time_ += time_step_;
  for (int f = 0; f < kFramesPerStep; ++f) dynamics_2019_ ? frame_2019(acceleration, steering) : frame(acceleration, steering);
  StepResult r;
  r.obs = observe();
  const double goal = goal_reward(achieved_features(), desired_features());
  const bool success = goal > -kSuccessReward;
  r.reward = goal + options_.collision_reward * (ego_.crashed ? 1.0 : 0.0);
  r.terminated = ego_.crashed || success;
  r.truncated = time_ >= duration_;
  r.info["is_success"] = success ? 1.0 : 0.0;
  last_success_ = success;
  r.info["crashed"] = ego_.crashed ? 1.0 : 0.0;
  return r;
}

nlohmann::json ParkingEnv::save_dynamics() const {
  nlohmann::json impact = nullptr;
  if (ego_.impact) impact = {(*ego_.impact)[0], (*ego_.impact)[1]};
  return {{"x", ego_.x}, {"y", ego_.y}, {"heading", ego_.heading}, {"speed", ego_.speed},
          {"crashed", ego_.crashed}, {"impact", impact}, {"goal_spot", goal_spot_}, {"time", time_},
          {"last_success", last_success_}};
}

void ParkingEnv::load_dynamics(const nlohmann::json& s) {
  VehicleState v;
  v.x = s.at("x").get<double>();
  v.y = s.at("y").get<double>();
  v.heading = s.at("heading").get<double>();
  v.speed = s.at("speed").get<double>();
  v.crashed = s.at("crashed").get<bool>();
  if (!s.at("impact").is_null()) v.impact = std::array<double, 2>{s["impact"][0].get<double>(), s["impact"][1].get<double>()};
  set_goal_spot(s.at("goal_spot").get<int>());
  ego_ = v;
  time_ = s.at("time").get<double>();
  last_success_ = s.at("last_success").get<bool>();
}

cv::Mat ParkingEnv::render() const {
  // Top view, highway-env's orientation (screen y grows with world y), 8 px/m.
  const double scale = 8.0;
  const int W = 640, H = 400;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(100, 100, 100));
  auto px = [&](double x, double y) {
    return cv::Point(static_cast<int>(std::lround(W / 2.0 + x * scale)), static_cast<int>(std::lround(H / 2.0 + y * scale)));
  };
  auto fill_box = [&](const ParkingBox& b, const cv::Scalar& colour) {
    std::vector<cv::Point> pts;
    const auto poly = b.polygon();
    for (int i = 0; i < 4; ++i) pts.push_back(px(poly[static_cast<size_t>(i)][0], poly[static_cast<size_t>(i)][1]));
    cv::fillConvexPoly(img, pts, colour, cv::LINE_AA);
  };
  for (const auto& s : spots_) {
    const double y1 = s.start_y, y2 = s.start_y + (s.heading > 0 ? 8.0 : -8.0);
    for (double side : {-2.0, 2.0}) cv::line(img, px(s.x + side, y1), px(s.x + side, y2), cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  const Spot& g = spots_[static_cast<size_t>(goal_spot_)];
  fill_box({g.x, g.y, g.heading, 2.0, 2.0}, cv::Scalar(50, 200, 0));  // the goal landmark (RGB)
  for (const auto& w : walls_) fill_box(w, cv::Scalar(60, 60, 60));
  const ParkingBox car{ego_.x, ego_.y, ego_.heading, kLength, kWidth};
  fill_box(car, ego_.crashed ? cv::Scalar(255, 100, 100) : cv::Scalar(50, 200, 255));
  // A mark on the front half, so the heading is visible.
  const double c = std::cos(ego_.heading), s = std::sin(ego_.heading);
  fill_box({ego_.x + c * kLength * 0.3, ego_.y + s * kLength * 0.3, ego_.heading, kLength * 0.2, kWidth * 0.8},
           cv::Scalar(20, 60, 140));
  return img;
}

}  // namespace mvrl
