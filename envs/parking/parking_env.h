// highway-env's parking (parking-v0), as in /work/shared/specs/envs.md §4:
// a kinematic bicycle driven by (acceleration, steering) in [-1, 1]^2 must
// stop in a goal spot with the spot's heading. 15 Hz simulation, 5 Hz policy
// (an action is held for 3 frames). Reward -(w . |achieved - desired|)^0.5,
// -5 on a crash; success (and termination) when the goal reward > -0.12.
//
// Layouts: "current" (highway-env since 2022-10: 14 spot columns, walls,
// 100 s = 500 steps, goal never the start spot) and "2019" (the paper's:
// 15 columns, no walls, 100 steps, goal from all 30 spots).
// Motion equations: "current" (since 2020-04: kinematic bicycle with slip
// angle, actions clipped) or, on the 2019 layout, "2019" (highway-env
// 7eb0d2bc, 2019-06-05: no slip angle, yaw rate v tan(delta) / 5, actions
// not clipped, and its reverse speed clamp a = max(a, 40 - v)).
//
// The observation is goal-conditioned (see envs/goal_env.h): [observation,
// achieved_goal, desired_goal], each x, y, vx, vy, cos h, sin h divided by
// [100, 100, 5, 5, 1, 1]; observation == achieved_goal.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "envs/env.h"
#include "envs/goal_env.h"

namespace mvrl {

struct ParkingOptions {
  std::string layout = "current";  // "current" or "2019"
  int64_t max_episode_steps = 0;   // 0 = the layout's limit (500 or 100)
  // Goal from every spot, the start spot too; unset = the layout's rule
  // (current: no, 2019: yes).
  std::optional<bool> goal_from_all_spots;
  double collision_reward = -5.0;
  // "current" or "2019" (only on the 2019 layout); unset = the layout's own.
  std::optional<std::string> dynamics;
};

// A rectangle on the plane (vehicle, wall): centre, heading, length along the heading, width.
struct ParkingBox {
  double x = 0, y = 0, heading = 0, length = 0, width = 0;
  std::array<std::array<double, 2>, 5> polygon() const;  // 4 corners and the closing one
  double diagonal() const;
};

struct SatResult {
  bool intersecting = false, will_intersect = false;
  std::array<double, 2> translation{0, 0};
};

// highway-env's utils.are_polygons_intersecting: the separating-axis test of
// two rectangles, also swept by their displacements over one frame.
SatResult sat_collision(const ParkingBox& a, const ParkingBox& b, std::array<double, 2> displacement_a,
                        std::array<double, 2> displacement_b);

class ParkingEnv : public Env, public GoalEnv {
 public:
  static constexpr double kLength = 5.0, kWidth = 2.0;
  static constexpr double kMaxSpeed = 40.0, kMinSpeed = -40.0;
  static constexpr double kMaxAccel = 5.0;
  static constexpr double kMaxSteer = 3.14159265358979323846 / 4;
  static constexpr int kFramesPerStep = 3;        // 15 Hz / 5 Hz
  static constexpr double kDt = 1.0 / 15.0;
  static constexpr double kSuccessReward = 0.12;  // success: goal reward > -0.12
  static constexpr double kRewardP = 0.5;
  static constexpr std::array<double, 6> kScales{100, 100, 5, 5, 1, 1};
  static constexpr std::array<double, 6> kWeights{1, 0.3, 0, 0, 0.02, 0.02};

  struct Spot {
    double x, y, heading;  // centre and lane heading
    double start_y;        // the lane's start (10 or -10); the lane runs 8 m from there
  };

  struct VehicleState {
    double x = 0, y = 0, heading = 0, speed = 0;
    bool crashed = false;
    std::optional<std::array<double, 2>> impact;  // applied on the next frame
  };

  explicit ParkingEnv(const ParkingOptions& options = {});

  const EnvSpec& spec() const override { return spec_; }
  // x, y, heading, speed, crashed, goal x, goal y, goal heading (metres, radians).
  std::vector<double> state() const override;
  cv::Mat render() const override;

  int64_t observation_dim() const override { return 6; }
  int64_t goal_dim() const override { return 6; }
  torch::Tensor compute_reward(const torch::Tensor& achieved, const torch::Tensor& desired) const override;
  torch::Tensor is_success(const torch::Tensor& achieved, const torch::Tensor& desired) const override;
  bool last_step_success() const override { return last_success_; }
  // The same on one pair, in double precision (what the env's step uses).
  static double goal_reward(const std::array<double, 6>& achieved, const std::array<double, 6>& desired);

  const std::vector<Spot>& spots() const { return spots_; }
  const std::vector<ParkingBox>& walls() const { return walls_; }
  int goal_spot() const { return goal_spot_; }
  // The spot highway-env calls the vehicle's lane: the closest by distance plus heading error.
  int closest_spot(double x, double y, double heading) const;
  const VehicleState& vehicle() const { return ego_; }
  // Puts the vehicle (and goal spot) in a given state: tests, hand-made cases.
  void set_vehicle(const VehicleState& v);
  void set_goal_spot(int spot);
  std::array<double, 6> achieved_features() const;
  std::array<double, 6> desired_features() const;

 protected:
  Vec do_reset() override;
  StepResult do_step(const Vec& action) override;
  nlohmann::json save_dynamics() const override;
  void load_dynamics(const nlohmann::json& s) override;

 private:
  void frame(double& acceleration, double& steering);
  void frame_2019(double& acceleration, double& steering);
  Vec observe() const;

  ParkingOptions options_;
  bool dynamics_2019_ = false;
  EnvSpec spec_;
  std::vector<Spot> spots_;
  std::vector<ParkingBox> walls_;
  bool goal_from_all_ = false;
  double duration_ = 0, time_step_ = 0;  // truncation when time_ >= duration_
  VehicleState ego_;
  int goal_spot_ = 0;
  double time_ = 0;
  bool last_success_ = false;
};

}  // namespace mvrl
