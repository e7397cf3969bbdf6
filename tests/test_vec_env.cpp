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
  for (int threads : {1, 2}) {
    VecEnv vec([&] { return make_multi_view_env(cfg); }, n, threads);
    std::vector<std::unique_ptr<MultiViewEnv>> singles;
    std::vector<MultiViewObs> single_obs;
    for (int i = 0; i < n; ++i) {
      singles.push_back(make_multi_view_env(cfg));
      single_obs.push_back(singles.back()->reset(derive_seed(77, static_cast<uint64_t>(i))));
    }
    VecObs obs = vec.reset(77);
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
      VecStep s = vec.step(actions);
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
