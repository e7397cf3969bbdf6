#include "envs/env.h"

#include <stdexcept>

namespace mvrl {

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

StepResult Env::step(const Vec& action) {
  if (needs_reset_)
    throw std::logic_error(spec().id + ": step() called " +
                           (elapsed_ == 0 ? "before reset()" : "after the episode ended; call reset()"));
  const std::string bad = spec().action_space.check(action, !clips_actions());
  if (!bad.empty()) throw std::invalid_argument(spec().id + ": bad action: " + bad);
  StepResult r = do_step(action);
  ++elapsed_;
  const int64_t limit = spec().max_episode_steps;
  // As Gymnasium's TimeLimit: truncated on the step that reaches the limit,
  // even when that step also terminates (learners then treat it as terminal).
  if (limit > 0 && elapsed_ >= limit) r.truncated = true;
  if (r.terminated || r.truncated) needs_reset_ = true;
  return r;
}

}  // namespace mvrl
