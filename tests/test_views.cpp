#include <cmath>

#include "envs/multi_view_env.h"
#include "envs/registry.h"
#include "test_helpers.h"

using namespace mvrl;

namespace {

EnvConfig two_view_config(json schedule = json::object()) {
  json j = {{"name", "cartpole"},
            {"views", {{{"name", "original"}, {"type", "identity"}}, {{"name", "noisy"}, {"type", "paper_noisy"}}}},
            {"schedule", schedule}};
  ConfigReader r(j, "env");
  return read_env_config(r);
}

}  // namespace

TEST_CASE("views: shapes of the paper's two views", "[views]") {
  auto env = make_multi_view_env(two_view_config());
  REQUIRE(env->num_views() == 2);
  REQUIRE(env->view_spaces()[0].shape == std::vector<int64_t>{4});
  REQUIRE(env->view_spaces()[1].shape == std::vector<int64_t>{6});  // 4 + 2 dummy dims
  const MultiViewObs o = env->reset(1);
  REQUIRE(o.views[0].size() == 4);
  REQUIRE(o.views[1].size() == 6);
  REQUIRE(o.present == std::vector<uint8_t>{1, 1});
  REQUIRE(o.active == -1);
}

TEST_CASE("views: noise statistics of the paper_noisy view", "[views]") {
  // normalize with mean 0, std 1 -> the view is x + N(0, 0.1^2), dummies 0 + noise.
  NormalizeView::Options norm;
  norm.mean = Vec(4, 0.0f);
  norm.std = Vec(4, 1.0f);
  auto view = make_paper_noisy_view(norm, 2, 0.0f, 0.1);
  EnvSpec spec;
  REQUIRE(view->bind(Space::box({4}, -1, 1), spec).shape == std::vector<int64_t>{6});
  Rng rng(3);
  const Vec x{0.5f, -1.0f, 2.0f, 0.0f};
  const int n = 20000;
  std::vector<double> sum(6, 0), sum2(6, 0);
  for (int i = 0; i < n; ++i) {
    const Vec y = view->observe(x, rng);
    for (int k = 0; k < 6; ++k) {
      const double e = y[k] - (k < 4 ? x[k] : 0.0);
      sum[k] += e;
      sum2[k] += e * e;
    }
  }
  for (int k = 0; k < 6; ++k) {
    REQUIRE(std::abs(sum[k] / n) < 0.005);
    REQUIRE(std::sqrt(sum2[k] / n) == Approx(0.1).epsilon(0.03));
  }
}

TEST_CASE("views: normalise uses the env's scale by default", "[views]") {
  auto env = make_multi_view_env(two_view_config());
  // No noise: compose normalize alone and compare with (x - mean) / std.
  NormalizeView v(NormalizeView::Options{});
  v.bind(env->spec().observation_space, env->spec());
  Rng rng(0);
  const Vec x{0.1f, 0.5f, -0.1f, 0.8f};
  const Vec y = v.observe(x, rng);
  for (int k = 0; k < 4; ++k) REQUIRE(y[k] == Approx((x[k] - env->spec().obs_mean[k]) / env->spec().obs_std[k]));
}

TEST_CASE("views: the env's measured statistics, pooled by default, random or policy on request", "[views]") {
  EnvSpec spec;
  spec.id = "test";
  spec.observation_space = Space::box({2}, -10.0f, 10.0f);
  spec.set_observation_stats({0.0f, 1.0f}, {1.0f, 0.0f}, {2.0f, 1.0f}, {3.0f, 0.0f});
  // The equal mixture: mean (0 + 2) / 2 = 1, var (1 + 9) / 2 + 1^2 = 6; a constant element keeps std 1.
  REQUIRE(spec.obs_mean[0] == Approx(1.0));
  REQUIRE(spec.obs_std[0] == Approx(std::sqrt(6.0)));
  REQUIRE(spec.obs_mean[1] == Approx(1.0));
  REQUIRE(spec.obs_std[1] == Approx(1.0));
  REQUIRE(spec.obs_random_std[1] == Approx(1.0));
  const Vec x{4.0f, 3.0f};
  Rng rng(0);
  auto normalised = [&](const char* stats) {
    json cfg = {{"type", "normalize"}};
    if (stats) cfg["stats"] = stats;
    ConfigReader r(cfg, "view");
    auto v = make_view(r);
    v->bind(spec.observation_space, spec);
    return v->observe(x, rng);
  };
  REQUIRE(normalised(nullptr)[0] == Approx(3.0 / std::sqrt(6.0)));
  REQUIRE(normalised("random")[0] == Approx(4.0));
  REQUIRE(normalised("policy")[0] == Approx(2.0 / 3.0));
  REQUIRE(normalised("policy")[1] == Approx(2.0));
  EnvSpec bare;
  bare.id = "bare";
  bare.observation_space = spec.observation_space;
  json cfg = {{"type", "normalize"}, {"stats", "random"}};
  ConfigReader r(cfg, "view");
  auto v = make_view(r);
  MVRL_REQUIRE_THROWS_CONTAINING(v->bind(bare.observation_space, bare), "has no measured random statistics");
  json bad = {{"type", "normalize"}, {"stats", "typical"}};
  ConfigReader rb(bad, "view");
  MVRL_REQUIRE_THROWS_CONTAINING(make_view(rb), "stats");
}

TEST_CASE("views: deterministic under a seed", "[views]") {
  auto a = make_multi_view_env(two_view_config());
  auto b = make_multi_view_env(two_view_config());
  REQUIRE(a->reset(9).views == b->reset(9).views);
  for (int t = 0; t < 50; ++t) {
    const Vec act{static_cast<float>(t % 2)};
    auto sa = a->step(act), sb = b->step(act);
    REQUIRE(sa.obs.views == sb.obs.views);
    if (sa.terminated || sa.truncated) {
      a->reset();
      b->reset();
    }
  }
  REQUIRE(a->reset(10).views != b->reset(9).views);
}

TEST_CASE("views: schedules choose one view per step, dropout fails sensors", "[views]") {
  {
    auto env = make_multi_view_env(two_view_config({{"mode", "fixed"}, {"view", 1}}));
    const auto o = env->reset(0);
    REQUIRE(o.active == 1);
    REQUIRE(o.present == std::vector<uint8_t>{0, 1});
    REQUIRE(o.views[0] == Vec(4, 0.0f));
  }
  {
    auto env = make_multi_view_env(two_view_config({{"mode", "round_robin"}}));
    REQUIRE(env->reset(0).active == 0);
    REQUIRE(env->step(Vec{0.0f}).obs.active == 1);
    REQUIRE(env->step(Vec{0.0f}).obs.active == 0);
  }
  {
    auto env = make_multi_view_env(two_view_config({{"mode", "random"}}));
    env->reset(0);
    int counts[2] = {0, 0};
    for (int t = 0; t < 2000; ++t) {
      auto s = env->step(Vec{static_cast<float>(t % 2)});
      counts[s.obs.active]++;
      if (s.terminated || s.truncated) env->reset();
    }
    REQUIRE(counts[0] > 850);
    REQUIRE(counts[1] > 850);
  }
  {
    auto env = make_multi_view_env(two_view_config({{"mode", "all"}, {"dropout", 0.3}, {"dropout_views", {1}}}));
    env->reset(0);
    int failed = 0, n = 4000;
    for (int t = 0; t < n; ++t) {
      auto s = env->step(Vec{static_cast<float>(t % 2)});
      REQUIRE(s.obs.present[0] == 1);  // view 0 may not fail
      if (!s.obs.present[1]) {
        ++failed;
        REQUIRE(s.obs.views[1] == Vec(6, 0.0f));
      }
      if (s.terminated || s.truncated) env->reset();
    }
    REQUIRE(failed / double(n) == Approx(0.3).margin(0.03));
  }
}

TEST_CASE("views: config errors name the view's path", "[views]") {
  auto read = [](json views) {
    json j = {{"name", "cartpole"}, {"views", views}};
    ConfigReader r(j, "env");
    return read_env_config(r);
  };
  MVRL_REQUIRE_THROWS_CONTAINING(read({{{"type", "fisheye"}}}), "env.views[0].type: expected one of");
  MVRL_REQUIRE_THROWS_CONTAINING(read({{{"type", "paper_noisy"}, {"noise_std", -1}}}),
                                 "env.views[0].noise_std: expected a number >= 0, got -1");
  MVRL_REQUIRE_THROWS_CONTAINING(read({{{"type", "normalize"}, {"mean", {1, 2}}}}),
                                 "env.views[0]: normalize view: mean and std need 4 values");
  MVRL_REQUIRE_THROWS_CONTAINING(read({{{"type", "identity"}, {"colour", 1}}}), "env.views[0].colour: unknown key");
  MVRL_REQUIRE_THROWS_CONTAINING(read({{{"name", "a"}}, {{"name", "a"}}}), "env.views[1].name: duplicate view name");
  MVRL_REQUIRE_THROWS_CONTAINING(read(json::array()), "env.views: expected at least one view");
}

TEST_CASE("views: a user view is one class and one registration", "[views]") {
  struct ScaleView : View {
    explicit ScaleView(float k) : k(k) {}
    std::string type() const override { return "scale"; }
    Space bind(const Space& in, const EnvSpec&) override { return in; }
    Vec observe(const Vec& x, Rng&) override {
      Vec y = x;
      for (auto& e : y) e *= k;
      return y;
    }
    std::unique_ptr<View> clone() const override { return std::make_unique<ScaleView>(*this); }
    float k;
  };
  register_view("scale", [](ConfigReader& c) {
    return std::make_unique<ScaleView>(static_cast<float>(c.number("k", 2.0)));
  });
  json j = {{"name", "cartpole"}, {"views", {{{"type", "identity"}}, {{"type", "scale"}, {"k", 3}}}}};
  ConfigReader r(j, "env");
  auto env = make_multi_view_env(read_env_config(r));
  const auto o = env->reset(0);
  for (int k = 0; k < 4; ++k) REQUIRE(o.views[1][k] == Approx(3 * o.views[0][k]));
}

TEST_CASE("views: observe_into overwrites an output of any size and content, as observe computes", "[views]") {
  // VecEnv reuses each env's output vectors from step to step: a view that
  // wrote in place must not keep anything of what the vector held before.
  auto env = make_multi_view_env(two_view_config());
  const EnvSpec& spec = env->spec();
  const Vec x{0.1f, -0.5f, 0.02f, 0.8f};
  const std::vector<json> configs = {
      {{"type", "identity"}},
      {{"type", "pad"}, {"dims", 3}, {"value", 0.5}},
      {{"type", "gaussian_noise"}, {"std", 0.2}},
      {{"type", "normalize"}},
      {{"type", "normalize"}, {"mode", "running"}},
      {{"type", "paper_noisy"}},
  };
  for (const json& cfg : configs) {
    INFO(cfg.dump());
    ConfigReader ra(cfg, "view"), rb(cfg, "view");
    auto fresh = make_view(ra), reused = make_view(rb);
    const Space out_space = fresh->bind(spec.observation_space, spec);
    reused->bind(spec.observation_space, spec);
    Rng rng_a(3), rng_b(3);
    Vec out(17, 123.0f);  // longer than any output, full of garbage
    for (int t = 0; t < 5; ++t) {
      Vec in = x;
      in[0] += 0.1f * static_cast<float>(t);
      const Vec expected = fresh->observe(in, rng_a);
      reused->observe_into(in, rng_b, out);
      REQUIRE(static_cast<int64_t>(expected.size()) == out_space.flat_size());
      REQUIRE(out == expected);
      out.resize(out.size() + 2, -7.0f);  // grow it again with garbage
    }
  }
  // The deterministic ones against their definitions.
  json pad = {{"type", "pad"}, {"dims", 2}, {"value", 0.5}};
  ConfigReader rp(pad, "view");
  auto p = make_view(rp);
  p->bind(spec.observation_space, spec);
  Rng rng(0);
  Vec out(9, 1.0f);
  p->observe_into(x, rng, out);
  REQUIRE(out == Vec{0.1f, -0.5f, 0.02f, 0.8f, 0.5f, 0.5f});
}
