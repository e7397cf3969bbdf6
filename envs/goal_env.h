// Goal-conditioned envs (Gymnasium-Robotics' GoalEnv, highway-env's parking):
// the observation vector is the dict {observation, achieved_goal,
// desired_goal} laid out flat as [observation(D), achieved(G), desired(G)],
// so every shared piece (Space, views, VecEnv, buffers) keeps one float
// vector per step. An env opts in by also deriving from GoalEnv.
//
// The views of a multi-view MDP model sensors of the state, not of the task:
// on a goal env they act on the observation part only, and the goals pass
// through in the hidden-state frame. make_view_for_env() does that wrapping,
// so configs name the same views as for any other env.
#pragma once

#include <memory>

#include <torch/torch.h>

#include "envs/env.h"
#include "envs/vec_env.h"
#include "envs/view.h"

namespace mvrl {

class GoalEnv {
 public:
  virtual ~GoalEnv() = default;
  virtual int64_t observation_dim() const = 0;  // D
  virtual int64_t goal_dim() const = 0;         // G
  // The goal reward for a batch: achieved, desired float [B, G] -> [B].
  // Used to relabel replayed transitions (HER); the env's own reward may add
  // terms outside the goal (parking: the collision penalty).
  virtual torch::Tensor compute_reward(const torch::Tensor& achieved, const torch::Tensor& desired) const = 0;
  virtual torch::Tensor is_success(const torch::Tensor& achieved, const torch::Tensor& desired) const = 0;
  // info["is_success"] of the latest step. reset() leaves it, so after a
  // VecEnv's automatic reset it still tells how the episode that just ended
  // ended (EpisodeEnd carries no info).
  virtual bool last_step_success() const = 0;
};

// The success of the episode env `i` of `vec` just ended; -1 for an env that is no GoalEnv.
double episode_success(VecEnv& vec, int i);

// The env as a GoalEnv, or nullptr.
const GoalEnv* as_goal_env(const Env& env);

// Applies `inner` to the first D entries and appends the 2G goal entries
// unchanged: a view's output is [view(observation), achieved, desired].
class GoalObservationView : public View {
 public:
  GoalObservationView(std::unique_ptr<View> inner, int64_t observation_dim, int64_t goal_dim);
  std::string type() const override { return inner_->type(); }
  Space bind(const Space& input, const EnvSpec& env) override;
  Vec observe(const Vec& input, Rng& rng) override;
  std::unique_ptr<View> clone() const override;
  nlohmann::json save_state() const override { return inner_->save_state(); }
  void load_state(const nlohmann::json& s) override { inner_->load_state(s); }

 private:
  std::unique_ptr<View> inner_;
  int64_t obs_dim_, goal_dim_;
};

// `view` itself for an ordinary env; wrapped in GoalObservationView for a goal env.
std::unique_ptr<View> make_view_for_env(std::unique_ptr<View> view, const Env& env);

}  // namespace mvrl
