#include "envs/registry.h"
#include "envs/vec_env.h"
#include "test_helpers.h"

using namespace mvrl;

namespace {

EnvConfig config() {
  json j = {{"name", "cartpole"},
            {"views", {{{"name", "original"}, {"type", "identity"}}, {{"name", "noisy"}, {"type", "paper_noisy"}}}}};
  ConfigReader r(j, "env");
  return read_env_config(r);
}

}  // namespace

TEST_CASE("vec_env: N seeded envs equal N single envs stepped alone", "[vec_env]") {
  const EnvConfig cfg = config();
  const int n = 5, steps = 300;
  // Owned results, the in-place buffers fed a tensor, and fed raw float rows.
  enum class Mode { kOwned, kInPlaceTensor, kInPlaceRows };
  for (int threads : {1, 2})
  for (Mode mode : {Mode::kOwned, Mode::kInPlaceTensor, Mode::kInPlaceRows}) {
    INFO("threads " << threads << " mode " << static_cast<int>(mode));
    VecEnv vec([&] { return make_multi_view_env(cfg); }, n, threads);
    std::vector<std::unique_ptr<MultiViewEnv>> singles;
    std::vector<MultiViewObs> single_obs;
    for (int i = 0; i < n; ++i) {
      singles.push_back(make_multi_view_env(cfg));
      single_obs.push_back(singles.back()->reset(derive_seed(77, static_cast<uint64_t>(i))));
    }
    VecObs obs = mode == Mode::kOwned ? vec.reset(77) : vec.reset_in_place(77);
    Rng rng(5);
    int episodes = 0;
    for (int t = 0; t < steps; ++t) {
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < 2; ++j) {
          const Vec& v = single_obs[static_cast<size_t>(i)].views[static_cast<size_t>(j)];
          REQUIRE(torch::equal(obs.views[static_cast<size_t>(j)][i], torch::tensor(v)));
        }
      torch::Tensor actions = torch::zeros({n}, torch::kInt64);
      for (int i = 0; i < n; ++i) actions[i] = rng.integer(2);
      const torch::Tensor rows = actions.to(torch::kFloat32);
      const VecStep s = mode == Mode::kOwned         ? vec.step(actions)
                        : mode == Mode::kInPlaceTensor ? vec.step_in_place(actions)
                                                       : vec.step_in_place(rows.data_ptr<float>());
      for (int i = 0; i < n; ++i) {
        MultiViewStep r = singles[static_cast<size_t>(i)]->step(Vec{static_cast<float>(actions[i].item<int64_t>())});
        REQUIRE(s.reward[i].item<float>() == static_cast<float>(r.reward));
        REQUIRE(s.terminated[i].item<bool>() == r.terminated);
        REQUIRE(s.truncated[i].item<bool>() == r.truncated);
        if (r.terminated || r.truncated) {
          REQUIRE(torch::equal(s.final_obs.views[0][i], torch::tensor(r.obs.views[0])));
          r.obs = singles[static_cast<size_t>(i)]->reset();
          ++episodes;
        }
        single_obs[static_cast<size_t>(i)] = r.obs;
      }
      obs = s.obs;
    }
    REQUIRE(episodes > 10);  // auto-reset was exercised
  }
}

TEST_CASE("vec_env: episode returns and lengths, bad action shapes are errors", "[vec_env]") {
  const EnvConfig cfg = config();
  VecEnv vec([&] { return make_multi_view_env(cfg); }, 3, 1);
  vec.reset(0);
  std::vector<int64_t> steps_since(3, 0);
  int ended = 0;
  for (int t = 0; t < 200; ++t) {
    VecStep s = vec.step(torch::ones({3}, torch::kInt64));
    for (auto& k : steps_since) ++k;
    for (const auto& e : s.episodes) {
      REQUIRE(e.length == steps_since[static_cast<size_t>(e.env)]);
      REQUIRE(e.ret == Approx(static_cast<double>(e.length)));  // cartpole: +1 per step
      steps_since[static_cast<size_t>(e.env)] = 0;
      ++ended;
    }
  }
  REQUIRE(ended > 0);
  MVRL_REQUIRE_THROWS_CONTAINING(vec.step(torch::ones({2}, torch::kInt64)), "expected 3 discrete actions");
  MVRL_REQUIRE_THROWS_CONTAINING(vec.step(torch::full({3}, 5, torch::kInt64)), "bad action");
  REQUIRE(vec.view_spaces()[1].flat_size() == 6);
}

TEST_CASE("vec_env: every env saves and restores its full state mid-episode", "[vec_env]") {
  for (const std::string name : {"cartpole", "pendulum", "pong"}) {
    json j = {{"name", name}, {"views", {{{"name", "a"}, {"type", name == "pong" ? "pong_preprocess" : "paper_noisy"}}}}};
    if (name == "pong") j["options"] = {{"sticky_action_prob", 0.25}};
    ConfigReader r(j, "env");
    const EnvConfig cfg = read_env_config(r);
    VecEnv a([&] { return make_multi_view_env(cfg); }, 2, 1), b([&] { return make_multi_view_env(cfg); }, 2, 1);
    a.reset(4);
    const Space& as = a.action_space();
    torch::manual_seed(0);
    auto act = [&] {
      return as.is_discrete() ? torch::randint(as.n, {2}, torch::kInt64) : torch::rand({2, as.flat_size()}) * 4 - 2;
    };
    for (int t = 0; t < 37; ++t) a.step(act());
    b.load_state(json::parse(a.save_state().dump()));  // through text, as in a checkpoint
    for (int t = 0; t < 300; ++t) {
      const torch::Tensor u = act();
      VecStep sa = a.step(u), sb = b.step(u);
      INFO(name << " step " << t);
      REQUIRE(torch::equal(sa.obs.views[0], sb.obs.views[0]));
      REQUIRE(torch::equal(sa.reward, sb.reward));
      REQUIRE(sa.episodes.size() == sb.episodes.size());
    }
  }
}

TEST_CASE("vec_env: in-place buffers are allocated once, double-buffer observations, zero other final rows",
          "[vec_env]") {
  const EnvConfig cfg = config();
  const int n = 4;
  VecEnv vec([&] { return make_multi_view_env(cfg); }, n, 1), owned([&] { return make_multi_view_env(cfg); }, n, 1);
  const VecObs& first = vec.reset_in_place(3);
  VecObs expected = owned.reset(3);
  REQUIRE(torch::equal(first.views[1], expected.views[1]));
  torch::Tensor prev_copy = first.views[1].clone();
  const float* prev_ptr = first.views[1].data_ptr<float>();
  std::vector<const float*> obs_ptrs;
  const float* final_ptr = nullptr;
  int ended = 0;
  for (int t = 0; t < 200; ++t) {
    // Alternating int64 and float64 actions: both read without a fresh tensor
    // per step on the first, converted once on the second.
    const torch::Tensor a = (t % 2 == 0) ? torch::full({n}, t % 4 < 2 ? 1 : 0, torch::kInt64)
                                         : torch::full({n, 1}, t % 4 < 2 ? 1.0 : 0.0, torch::kFloat64);
    const VecStep& s = vec.step_in_place(a);
    const VecStep o = owned.step(a);
    // The previous observation is still intact beside the new one.
    REQUIRE(prev_ptr != s.obs.views[1].data_ptr<float>());
    REQUIRE(torch::equal(torch::from_blob(const_cast<float*>(prev_ptr), {n, 6}), prev_copy));
    for (size_t j = 0; j < 2; ++j) {
      REQUIRE(torch::equal(s.obs.views[j], o.obs.views[j]));
      REQUIRE(torch::equal(s.final_obs.views[j], o.final_obs.views[j]));  // zero rows included
    }
    REQUIRE(torch::equal(s.obs.present, o.obs.present));
    REQUIRE(torch::equal(s.final_obs.present, o.final_obs.present));
    REQUIRE(torch::equal(s.reward, o.reward));
    REQUIRE(torch::equal(s.terminated, o.terminated));
    REQUIRE(torch::equal(s.truncated, o.truncated));
    REQUIRE(s.episodes.size() == o.episodes.size());
    for (size_t k = 0; k < s.episodes.size(); ++k) {
      REQUIRE(s.episodes[k].env == o.episodes[k].env);
      REQUIRE(s.episodes[k].ret == o.episodes[k].ret);
    }
    ended += static_cast<int>(s.episodes.size());
    obs_ptrs.push_back(s.obs.views[1].data_ptr<float>());
    if (final_ptr == nullptr) final_ptr = s.final_obs.views[1].data_ptr<float>();
    REQUIRE(s.final_obs.views[1].data_ptr<float>() == final_ptr);
    prev_ptr = s.obs.views[1].data_ptr<float>();
    prev_copy = s.obs.views[1].clone();
  }
  REQUIRE(ended > 10);
  // Two observation buffers in turn, for the whole run.
  for (size_t t = 2; t < obs_ptrs.size(); ++t) REQUIRE(obs_ptrs[t] == obs_ptrs[t - 2]);
  REQUIRE(obs_ptrs[0] != obs_ptrs[1]);
  // Bad input is refused the same way on the in-place path, before any env moves.
  MVRL_REQUIRE_THROWS_CONTAINING(vec.step_in_place(torch::ones({n + 1}, torch::kInt64)), "expected 4 discrete actions");
  const int64_t elapsed = vec.env(0).env().elapsed_steps();
  const torch::Tensor bad = torch::tensor({0, 1, 2, 0}, torch::kInt64);
  MVRL_REQUIRE_THROWS_CONTAINING(vec.step_in_place(bad), "env 2");
  REQUIRE(vec.env(0).env().elapsed_steps() == elapsed);
}
