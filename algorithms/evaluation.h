// Test episodes of a policy in one view (or all views) of a multi-view env.
#pragma once

#include <vector>

#include "algorithms/policy.h"
#include "envs/registry.h"

namespace mvrl {

struct EvalResult {
  std::vector<double> returns;
  std::vector<int64_t> lengths;
  // Per episode, where the env reports info["is_success"] (goal-conditioned
  // envs); empty otherwise.
  std::vector<double> successes;
  // A stop was requested (core/signals.h) before the episodes finished: the
  // result is incomplete and must not be logged.
  bool interrupted = false;
  double mean_return() const;
  double success_rate() const;  // mean of successes; NaN when none are reported
  double std_return() const;
};

// Runs `episodes` complete episodes on `num_envs` parallel copies of the env
// under `schedule` (fixed(j): the policy sees only view j), seeded by `seed`.
// Episodes are assigned to envs in order, so the result does not depend on
// which env finishes first. Polls stop_requested() every step.
EvalResult evaluate(Policy& policy, const EnvConfig& env, const ViewSchedule& schedule, int episodes,
                    uint64_t seed, int num_envs, bool deterministic = true);

}  // namespace mvrl
