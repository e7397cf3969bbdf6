// D_rand of the paper's algorithms 1 and 2: episodes of a uniform random
// policy with every view observed at once. The first `policy_episodes` keep
// the policy view's frames, the first `other_episodes` keep the other views'
// (the few-shot experiment varies the latter with the former fixed); every
// step taken counts as an interaction either way.
#pragma once

#include <cstdint>
#include <vector>

#include "algorithms/mv_pt/episode_buffer.h"
#include "envs/registry.h"

namespace mvrl {

class DataParallelGroup;

// Returns the environment interactions used. Data-parallel (`group`): this
// rank gathers its share, rollouts rank, rank + W, ... of each count (the
// caller derives `seed` per rank), and the return is every rank's sum.
int64_t gather_random_rollouts(const EnvConfig& env, int64_t policy_episodes, int64_t other_episodes,
                               int64_t policy_view, uint64_t seed, EpisodeBuffer& buffer,
                               DataParallelGroup* group = nullptr);

// Each view's transitions in `buffer`, summed over the data-parallel ranks
// when `group` is given (a collective: every rank calls it at the same point).
std::vector<int64_t> transitions_per_view(const EpisodeBuffer& buffer, DataParallelGroup* group);

}  // namespace mvrl
