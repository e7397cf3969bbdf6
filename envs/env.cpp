#include "envs/env.h"

#include <cmath>
#include <stdexcept>

namespace mvrl {

void EnvSpec::set_observation_stats(const Vec& random_mean, const Vec& random_std, const Vec& policy_mean,
                                    const Vec& policy_std) {
  const size_t n = random_mean.size();
  if (random_std.size() != n || policy_mean.size() != n || policy_std.size() != n)
    throw std::invalid_argument("EnvSpec::set_observation_stats: statistics of different sizes");
  // A constant element (std 0) keeps unit scale.
  auto scale = [](float s) { return s > 0 ? s : 1.0f; };
  obs_random_mean = random_mean;
  obs_policy_mean = policy_mean;
  obs_random_std.clear();
  obs_policy_std.clear();
  obs_mean.clear();
  obs_std.clear();
  for (size_t i = 0; i < n; ++i) {
    obs_random_std.push_back(scale(random_std[i]));
    obs_policy_std.push_back(scale(policy_std[i]));
    const float d = 0.5f * (random_mean[i] - policy_mean[i]);
    obs_mean.push_back(0.5f * (random_mean[i] + policy_mean[i]));
    obs_std.push_back(scale(std::sqrt(0.5f * (random_std[i] * random_std[i] + policy_std[i] * policy_std[i]) + d * d)));
  }
}

Vec Env::reset(std::optional<uint64_t> seed) {
  if (seed) {
    rng_.reseed(*seed);
    seeded_ = true;
  } else if (!seeded_) {
    rng_.reseed(0);
    seeded_ = true;
  }
  elapsed_ = 0;
  needs_reset_ = false;
  return do_reset();
}

nlohmann::json Env::save_dynamics() const {
  throw std::logic_error(spec().id + ": this env cannot save its state (checkpoint/resume unsupported)");
}

void Env::load_dynamics(const nlohmann::json&) {
  throw std::logic_error(spec().id + ": this env cannot load a saved state");
}

nlohmann::json Env::save_state() const {
  return {{"dynamics", save_dynamics()}, {"rng", rng_.state()}, {"seeded", seeded_},
          {"needs_reset", needs_reset_}, {"elapsed", elapsed_}};
}

void Env::load_state(const nlohmann::json& s) {
  try {
    load_dynamics(s.at("dynamics"));
    rng_.set_state(s.at("rng").get<std::string>());
    seeded_ = s.at("seeded").get<bool>();
    needs_reset_ = s.at("needs_reset").get<bool>();
    elapsed_ = s.at("elapsed").get<int64_t>();
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(spec().id + ": saved env state is malformed: " + e.what());
  }
}

std::string Env::check_action(const Vec& action) const {
  const std::string bad = spec().action_space.check(action, !clips_actions());
  return bad.empty() ? bad : spec().id + ": bad action: " + bad;
}

StepResult Env::step(const Vec& action) {
  StepResult r;
  step_into(action, r);
  return r;
}

void Env::step_into(const Vec& action, StepResult& r) {
  if (needs_reset_)
    throw std::logic_error(spec().id + ": step() called " +
                           (elapsed_ == 0 ? "before reset()" : "after the episode ended; call reset()"));
  const std::string bad = check_action(action);
  if (!bad.empty()) throw std::invalid_argument(bad);
  do_step_into(action, r);
  r.truncated = false;
  ++elapsed_;
  const int64_t limit = spec().max_episode_steps;
  // As Gymnasium's TimeLimit: truncated on the step that reaches the limit,
  // even when that step also terminates (learners then treat it as terminal).
  if (limit > 0 && elapsed_ >= limit) r.truncated = true;
  if (r.terminated || r.truncated) needs_reset_ = true;
}

}  // namespace mvrl
