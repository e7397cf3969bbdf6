// A test episode of a trained policy as people look at it: render() frames
// with the image views beside them and a caption (method, view, step,
// return so far), written as a video and, at one step, as a PNG.
#pragma once

#include <cstdint>
#include <string>

#include "algorithms/policy.h"
#include "envs/registry.h"

namespace mvrl {

struct EpisodeVideoOptions {
  std::string video_file;  // .avi (MJPG) or .mp4 (mp4v); "" = none
  std::string png_file;    // "" = none
  int64_t png_step = -1;   // the step drawn to png_file; -1 = the middle of the episode
  double fps = 30.0;
  std::string caption;     // first part of every frame's caption ("ppo, view noisy")
  int64_t env_index = 0;   // which of evaluate()'s envs: its first episode is recorded
};

struct EpisodeVideo {
  double ret = 0.0;
  int64_t length = 0;
};

// Runs one episode of `policy` in `env` under `schedule`: the first test
// episode of evaluate()'s env `options.env_index` with the same `seed`, and draws a frame
// before every step and after the last. Throws std::invalid_argument when
// the env cannot render or the video cannot be written.
EpisodeVideo record_episode(Policy& policy, const EnvConfig& env, const ViewSchedule& schedule, uint64_t seed,
                            const EpisodeVideoOptions& options, bool deterministic = true);

}  // namespace mvrl
