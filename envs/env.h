// The environment interface, shaped like Gymnasium's: reset(seed) and
// step(action) returning observation, reward, terminated, truncated, info.
// Every env also exposes its hidden state (the paper's rewards are defined on
// it, and views may observe it) and can render an RGB frame.
//
// A new env derives from Env, fills spec() and implements do_reset() and
// do_step(); the base class does seeding, action checks, step counting and
// time-limit truncation, the same for every env.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core/mat.hpp>

#include "core/rng.h"
#include "envs/space.h"

namespace mvrl {

using Info = std::map<std::string, double>;

struct EnvSpec {
  std::string id;                // "cartpole-v0"
  Space observation_space;
  Space action_space;
  int64_t max_episode_steps = 0;  // 0 = no time limit
  double reward_threshold = 0.0;  // "solved" return, where the task defines one
  // Per-element location and scale of observations, measured from rollouts
  // by mvrl_obs_stats (docs/normalisation.md): under uniform random actions,
  // under a trained policy, and (obs_mean / obs_std, what normalising views
  // use unless told otherwise) their equal mixture, which keeps each
  // element's signal both in the random rollouts a model learns from first
  // and in the states a trained agent visits. Empty: not measured.
  Vec obs_mean, obs_std;
  Vec obs_random_mean, obs_random_std, obs_policy_mean, obs_policy_std;
  // Sets all three from the random and policy statistics (std 0 -> 1).
  void set_observation_stats(const Vec& random_mean, const Vec& random_std, const Vec& policy_mean,
                             const Vec& policy_std);
};

struct StepResult {
  Vec obs;
  double reward = 0.0;
  bool terminated = false;  // the MDP reached a terminal state
  bool truncated = false;   // cut by the time limit: bootstrap, do not treat as terminal
  Info info;
};

class Env {
 public:
  virtual ~Env() = default;

  virtual const EnvSpec& spec() const = 0;

  // With a seed, the env's RNG restarts from it; without, it continues (the
  // very first reset without a seed behaves as seed 0, so runs are reproducible).
  Vec reset(std::optional<uint64_t> seed = std::nullopt);
  // Throws std::invalid_argument for an action outside the action space and
  // std::logic_error when called before reset() or after the episode ended.
  StepResult step(const Vec& action);
  // step() written into `out`, reusing its vectors' capacity: what VecEnv
  // calls, so that envs with an in-place do_step_into allocate nothing.
  void step_into(const Vec& action, StepResult& out);
  // "" when step() would accept `action`, else what is wrong with it (the
  // message step() throws), so a batch can be checked before any env moves.
  std::string check_action(const Vec& action) const;

  virtual std::vector<double> state() const = 0;  // the hidden state
  virtual cv::Mat render() const { return {}; }   // RGB; empty when the env cannot draw

  // Everything that determines the future (dynamics, RNG, step counter), so
  // a resumed run continues exactly where a checkpoint was taken.
  nlohmann::json save_state() const;
  void load_state(const nlohmann::json& state);

  int64_t elapsed_steps() const { return elapsed_; }
  bool needs_reset() const { return needs_reset_; }

 protected:
  virtual Vec do_reset() = 0;
  virtual StepResult do_step(const Vec& action) = 0;  // sets terminated; the base sets truncated
  // The same step written into `out` (every field set); envs whose step is
  // cheap override it, the default moves do_step's result in.
  virtual void do_step_into(const Vec& action, StepResult& out) { out = do_step(action); }
  Rng& rng() { return rng_; }
  // The env's own dynamic state for save_state(); envs that cannot save it
  // keep the default, which throws (resume then is refused, not wrong).
  virtual nlohmann::json save_dynamics() const;
  virtual void load_dynamics(const nlohmann::json& state);
  // Box actions outside the bounds are clipped by the env (true) or rejected.
  virtual bool clips_actions() const { return true; }

 private:
  Rng rng_;
  bool seeded_ = false;
  bool needs_reset_ = true;
  int64_t elapsed_ = 0;
};

}  // namespace mvrl
