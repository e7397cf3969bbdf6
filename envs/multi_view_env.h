// A multi-view MDP: one env (the hidden dynamics) seen through N views.
// Each step it returns either every view's observation of the same state
// ("all", what MV-MF and model training need) or one view chosen by a
// schedule (the general setting, where the view i_t varies over time).
// A sensor can fail: with probability `dropout` per step and view, the
// observation is replaced (zeros or noise) and marked absent.
#pragma once

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "envs/env.h"
#include "envs/view.h"

namespace mvrl {

// What a failed sensor returns: zeros, or Gaussian noise of failure_noise_std.
enum class SensorFailure { kZeros, kNoise };
inline const std::vector<std::pair<std::string, SensorFailure>>& sensor_failure_names() {
  static const std::vector<std::pair<std::string, SensorFailure>> names{{"zeros", SensorFailure::kZeros},
                                                                         {"noise", SensorFailure::kNoise}};
  return names;
}

struct ViewSchedule {
  enum class Kind { All, Fixed, RoundRobin, Random };
  Kind kind = Kind::All;
  int fixed_view = 0;           // Kind::Fixed
  double dropout = 0.0;         // per step, per view: probability the sensor fails
  std::vector<int> dropout_views;  // which views may fail (empty = all)
  SensorFailure failure = SensorFailure::kZeros;
  double failure_noise_std = 1.0;

  static ViewSchedule all() { return {}; }
  static ViewSchedule fixed(int view) {
    ViewSchedule s;
    s.kind = Kind::Fixed;
    s.fixed_view = view;
    return s;
  }
};

struct MultiViewObs {
  std::vector<Vec> views;        // one per view; unobserved views are zeros
  std::vector<uint8_t> present;  // 1 where the view was observed and its sensor worked
  int active = -1;               // the scheduled view, -1 in "all" mode
};

struct MultiViewStep {
  MultiViewObs obs;
  double reward = 0.0;
  bool terminated = false;
  bool truncated = false;
  Info info;
};

class MultiViewEnv {
 public:
  MultiViewEnv(std::unique_ptr<Env> env, std::vector<std::unique_ptr<View>> views,
               std::vector<std::string> view_names, ViewSchedule schedule = {});
  MultiViewEnv(const MultiViewEnv&) = delete;
  MultiViewEnv& operator=(const MultiViewEnv&) = delete;

  MultiViewObs reset(std::optional<uint64_t> seed = std::nullopt);
  MultiViewStep step(const Vec& action);
  // The same, written into `out` with its vectors' capacity reused: a
  // VecEnv step through these allocates nothing for envs and views that
  // write in place.
  void reset_into(std::optional<uint64_t> seed, MultiViewObs& out);
  void step_into(const Vec& action, MultiViewStep& out);

  int num_views() const { return static_cast<int>(views_.size()); }
  const std::vector<Space>& view_spaces() const { return spaces_; }
  const std::vector<std::string>& view_names() const { return names_; }
  const EnvSpec& spec() const { return env_->spec(); }
  const Space& action_space() const { return env_->spec().action_space; }
  Env& env() { return *env_; }
  const Env& env() const { return *env_; }
  const ViewSchedule& schedule() const { return schedule_; }
  void set_schedule(const ViewSchedule& s);
  nlohmann::json save_state() const;  // env, views, every RNG stream
  void load_state(const nlohmann::json& s);

 private:
  void observe_into(const Vec& base, MultiViewObs& o);

  std::unique_ptr<Env> env_;
  std::vector<std::unique_ptr<View>> views_;
  std::vector<std::string> names_;
  std::vector<Space> spaces_;
  std::vector<Rng> view_rngs_;
  Rng schedule_rng_;
  ViewSchedule schedule_;
  int64_t t_ = 0;
  bool seeded_ = false;
  StepResult base_step_;  // the wrapped env's step, reused
};

}  // namespace mvrl
