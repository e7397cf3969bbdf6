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
