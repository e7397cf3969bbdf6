#include "envs/pong/pong_bench.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "core/rng.h"
#include "envs/pong/game.h"
#include "envs/vec_env.h"

namespace mvrl::pong {

// Pong's throughput: the game alone (emulated frames), a single env giving
// the raw frame or Γo, and a VecEnv with the configured views on a Γo base.
json benchmark(const EnvConfig& cfg, const EnvBenchOptions& a) {
  using clock = std::chrono::steady_clock;
  const int64_t steps = a.steps > 0 ? a.steps : 50000;
  const int frame_skip = cfg.options.value("frame_skip", 4);
  auto seconds_since = [](clock::time_point t0) { return std::chrono::duration<double>(clock::now() - t0).count(); };
  double game_fps;
  {
    PongGame game;
    Rng rng(1), actions(2);
    game.reset(rng);
    const int64_t frames = steps * frame_skip;
    const auto t0 = clock::now();
    for (int64_t t = 0; t < frames; ++t) {
      game.step(static_cast<int>(actions.integer(6)), rng);
      if (game.game_over()) game.reset(rng);
    }
    game_fps = frames / seconds_since(t0);
  }
  auto single = [&](const std::string& obs) {
    json options = cfg.options;
    options["obs"] = obs;
    auto env = make_env("pong", options);
    Rng rng(1);
    env->reset(a.seed);
    const auto t0 = clock::now();
    for (int64_t t = 0; t < steps; ++t) {
      StepResult r = env->step({static_cast<float>(rng.integer(6))});
      if (r.terminated || r.truncated) env->reset();
    }
    return steps / seconds_since(t0);
  };
  const double raw_sps = single("raw"), pre_sps = single("preprocessed");
  const int64_t iters = std::max<int64_t>(1, steps / a.num_envs);
  const torch::Tensor actions = torch::randint(6, {iters, a.num_envs}, torch::kInt64);
  // Owned results (step) or the in-place buffers (step_in_place, the actions as float rows).
  const torch::Tensor action_rows = actions.to(torch::kFloat32).contiguous();
  auto vec_steps_per_s = [&](const EnvConfig& c, bool in_place) {
    VecEnv vec([&] { return make_multi_view_env(c); }, a.num_envs, a.threads);
    vec.reset(a.seed);
    const auto t0 = clock::now();
    for (int64_t t = 0; t < iters; ++t) {
      if (in_place)
        vec.step_in_place(action_rows.data_ptr<float>() + t * a.num_envs);
      else
        vec.step(actions[t]);
    }
    return iters * a.num_envs / seconds_since(t0);
  };
  // The configured views on a Γo base, and the raw frame itself as the one view.
  EnvConfig vcfg = cfg;
  vcfg.options["obs"] = "preprocessed";
  const double vec_sps = vec_steps_per_s(vcfg, false), vec_in_place_sps = vec_steps_per_s(vcfg, true);
  EnvConfig rcfg = cfg;
  rcfg.options["obs"] = "raw";
  rcfg.views = json::array({json{{"type", "identity"}}});
  rcfg.view_names = {"raw"};
  const double vec_raw_sps = vec_steps_per_s(rcfg, false), vec_raw_in_place_sps = vec_steps_per_s(rcfg, true);
  const int64_t views = static_cast<int64_t>(vcfg.view_names.size());
  json line = {
      {"env", "pong"},
      {"steps", steps},
      {"frame_skip", frame_skip},
      {"game_only_emulated_frames_per_s", std::round(game_fps)},
      {"single_env_raw", {{"steps_per_s", std::round(raw_sps)}, {"emulated_frames_per_s", std::round(raw_sps * frame_skip)}}},
      {"single_env_preprocessed",
       {{"steps_per_s", std::round(pre_sps)}, {"emulated_frames_per_s", std::round(pre_sps * frame_skip)}}},
      {"vec_env",
       {{"num_envs", a.num_envs},
        {"threads", a.threads},
        {"views", views},
        {"steps_per_s", std::round(vec_sps)},
        {"emulated_frames_per_s", std::round(vec_sps * frame_skip)},
        {"view_frames_64x64_per_s", std::round(vec_sps * views)},
        {"in_place_steps_per_s", std::round(vec_in_place_sps)}}},
      {"vec_env_raw",
       {{"num_envs", a.num_envs},
        {"threads", a.threads},
        {"steps_per_s", std::round(vec_raw_sps)},
        {"emulated_frames_per_s", std::round(vec_raw_sps * frame_skip)},
        {"in_place_steps_per_s", std::round(vec_raw_in_place_sps)}}}};
  return line;
}

}  // namespace mvrl::pong
