#include "envs/pong/collect.h"

#include <chrono>
#include <cstdio>
#include <stdexcept>

#include "core/progress.h"
#include "envs/pong/dataset.h"
#include "envs/vec_env.h"

namespace mvrl::pong {

CollectConfig read_collect_config(ConfigReader& c) {
  CollectConfig x;
  x.name = read_run_name(c);
  x.seed = static_cast<uint64_t>(c.integer("seed", 0, Range::at_least(0)));
  x.episodes = c.integer("episodes", Range::closed(1, 1e9));
  x.policy = c.string("policy", std::string("random"), {"random"});
  auto env = c.object("env");
  x.env = read_env_config(env);
  if (x.env.view_names.size() != 1) env.fail("views", "the collector stores exactly one view (its Γo frames)");
  auto probe = make_multi_view_env(x.env);
  const Space& s = probe->view_spaces()[0];
  const bool image = s.shape.size() == 3 && s.shape[0] == 1;
  bool unit = image;
  for (size_t k = 0; unit && k < s.low.size(); ++k) unit = s.low[k] == 0.0f && s.high[k] == 1.0f;
  if (!unit) env.fail("views", "the view must give [1, H, W] frames in [0, 1] (pong_preprocess), got " + s.describe());
  if (!probe->action_space().is_discrete() || probe->action_space().n > 256)
    env.fail("name", "the collector needs a discrete action space of at most 256 actions");
  c.finish();
  return x;
}

CollectResult collect_dataset(const CollectConfig& x, const std::string& file, bool show_progress) {
  VecEnv vec([&] { return make_multi_view_env(x.env); }, x.env.num_envs, x.env.threads);
  const Space& space = vec.view_spaces()[0];
  const int H = static_cast<int>(space.shape[1]), W = static_cast<int>(space.shape[2]);
  const int64_t fs = static_cast<int64_t>(H) * W;
  const int64_t n_actions = vec.action_space().n;
  DatasetWriter writer(file, H, W, static_cast<int>(n_actions));
  const int N = vec.num_envs();

  // Each env's episode in progress; `keep` is false for episodes started
  // after the first `episodes`, whose data is dropped.
  std::vector<Episode> current(static_cast<size_t>(N));
  std::vector<bool> keep(static_cast<size_t>(N));
  int64_t started = 0;
  auto append_frame = [&](int i, const torch::Tensor& views) {
    const float* p = views.data_ptr<float>() + i * fs;
    auto& f = current[static_cast<size_t>(i)].frames;
    for (int64_t k = 0; k < fs; ++k) f.push_back(quantize(p[k]));
  };
  auto start_episode = [&](int i, const torch::Tensor& views) {
    current[static_cast<size_t>(i)] = Episode{};
    keep[static_cast<size_t>(i)] = started < x.episodes;
    ++started;
    if (keep[static_cast<size_t>(i)]) append_frame(i, views);
  };

  CollectResult res;
  double return_sum = 0;
  Rng policy_rng(derive_seed(x.seed, RngStream::kPongCollectPolicy));
  Progress progress("collect " + x.name, x.episodes, "episodes");
  const auto t0 = std::chrono::steady_clock::now();
  VecObs obs = vec.reset(x.seed);
  for (int i = 0; i < N; ++i) start_episode(i, obs.views[0]);
  while (writer.episodes() < x.episodes) {
    torch::Tensor actions = torch::empty({N}, torch::kInt64);
    int64_t* ap = actions.data_ptr<int64_t>();
    for (int i = 0; i < N; ++i) ap[i] = policy_rng.integer(n_actions);
    VecStep s = vec.step(actions);
    res.env_steps += N;
    const float* rp = s.reward.data_ptr<float>();
    const bool* term = s.terminated.data_ptr<bool>();
    const bool* trunc = s.truncated.data_ptr<bool>();
    for (int i = 0; i < N; ++i) {
      const size_t k = static_cast<size_t>(i);
      const bool ended = term[i] || trunc[i];
      if (keep[k]) {
        Episode& e = current[k];
        e.actions.push_back(static_cast<uint8_t>(ap[i]));
        // Pong's summed reward is a small integer; the paper's model clips it to its sign.
        e.rewards.push_back(static_cast<int8_t>(std::max(-127.0f, std::min(127.0f, rp[i]))));
        append_frame(i, ended ? s.final_obs.views[0] : s.obs.views[0]);
        if (ended) {
          e.terminated = term[i];
          e.truncated = trunc[i] && !term[i];
          if (writer.episodes() < x.episodes) {
            writer.write(e);
            int64_t ret = 0;
            for (int8_t r : e.rewards) ret += r;
            return_sum += static_cast<double>(ret);
            res.terminated += e.terminated;
            res.truncated += e.truncated;
          }
        }
      }
      if (ended) start_episode(i, s.obs.views[0]);
    }
    if (show_progress) {
      char extra[96];
      std::snprintf(extra, sizeof extra, "%lld frames, %.0f MB", static_cast<long long>(writer.frames()),
                    writer.bytes() / 1e6);
      progress.update(writer.episodes(), extra);
    }
  }
  writer.close();
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  res.episodes = writer.episodes();
  res.frames = writer.frames();
  res.bytes = writer.bytes();
  res.mean_return = return_sum / static_cast<double>(res.episodes);
  res.mean_length = static_cast<double>(res.frames - res.episodes) / static_cast<double>(res.episodes);
  if (show_progress) progress.finish();
  return res;
}

}  // namespace mvrl::pong
