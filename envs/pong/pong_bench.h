// Pong's own throughput benchmark (mvrl_env bench --env pong): the game
// alone in emulated frames per second, a single env giving the raw frame or
// the preprocessed Γo, and a VecEnv with the configured views on a Γo base,
// owned and in place.
#pragma once

#include "envs/registry.h"

namespace mvrl::pong {

json benchmark(const EnvConfig& config, const EnvBenchOptions& options);

}  // namespace mvrl::pong
