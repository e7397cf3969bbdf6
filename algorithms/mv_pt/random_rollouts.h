// D_rand of the paper's algorithms 1 and 2: episodes of a uniform random
// policy with every view observed at once. The first `policy_episodes` keep
// the policy view's frames, the first `other_episodes` keep the other views'
// (the few-shot experiment varies the latter with the former fixed); every
// step taken counts as an interaction either way.
#pragma once

#include <cstdint>

#include "algorithms/mv_pt/episode_buffer.h"
#include "envs/registry.h"

namespace mvrl {

// Returns the environment interactions used.
int64_t gather_random_rollouts(const EnvConfig& env, int64_t policy_episodes, int64_t other_episodes,
                               int64_t policy_view, uint64_t seed, EpisodeBuffer& buffer);

}  // namespace mvrl
