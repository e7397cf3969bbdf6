#include "envs/goal_env.h"

#include <stdexcept>

namespace mvrl {

const GoalEnv* as_goal_env(const Env& env) { return dynamic_cast<const GoalEnv*>(&env); }

double episode_success(VecEnv& vec, int i) {
  const GoalEnv* g = as_goal_env(vec.env(i).env());
  return g ? (g->last_step_success() ? 1.0 : 0.0) : -1.0;
}

GoalObservationView::GoalObservationView(std::unique_ptr<View> inner, int64_t observation_dim, int64_t goal_dim)
    : inner_(std::move(inner)), obs_dim_(observation_dim), goal_dim_(goal_dim) {
  if (!inner_) throw std::invalid_argument("goal observation view: no inner view");
}

Space GoalObservationView::bind(const Space& input, const EnvSpec& env) {
  const int64_t n = obs_dim_ + 2 * goal_dim_;
  if (input.is_discrete() || input.shape.size() != 1 || input.flat_size() != n)
    throw std::invalid_argument("goal observation view: expected Box(" + std::to_string(n) + ",), got " +
                                input.describe());
  const auto head = [&](const Vec& v) { return v.size() == static_cast<size_t>(n) ? Vec(v.begin(), v.begin() + obs_dim_) : v; };
  EnvSpec part = env;
  part.observation_space = Space::box({obs_dim_}, head(input.low), head(input.high));
  for (Vec EnvSpec::*stat : {&EnvSpec::obs_mean, &EnvSpec::obs_std, &EnvSpec::obs_random_mean,
                             &EnvSpec::obs_random_std, &EnvSpec::obs_policy_mean, &EnvSpec::obs_policy_std})
    part.*stat = head(env.*stat);
  const Space inner = inner_->bind(part.observation_space, part);
  if (inner.is_discrete() || inner.shape.size() != 1)
    throw std::invalid_argument("goal observation view: the view of the observation part must be a 1-D Box, got " +
                                inner.describe());
  Vec lo = inner.low, hi = inner.high;
  lo.insert(lo.end(), input.low.begin() + obs_dim_, input.low.end());
  hi.insert(hi.end(), input.high.begin() + obs_dim_, input.high.end());
  return Space::box({inner.shape[0] + 2 * goal_dim_}, lo, hi);
}

Vec GoalObservationView::observe(const Vec& input, Rng& rng) {
  Vec y = inner_->observe(Vec(input.begin(), input.begin() + obs_dim_), rng);
  y.insert(y.end(), input.begin() + obs_dim_, input.end());
  return y;
}

std::unique_ptr<View> GoalObservationView::clone() const {
  return std::make_unique<GoalObservationView>(inner_->clone(), obs_dim_, goal_dim_);
}

std::unique_ptr<View> make_view_for_env(std::unique_ptr<View> view, const Env& env) {
  const GoalEnv* goal = as_goal_env(env);
  if (!goal) return view;
  return std::make_unique<GoalObservationView>(std::move(view), goal->observation_dim(), goal->goal_dim());
}

}  // namespace mvrl
