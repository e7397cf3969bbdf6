#include <cmath>
#include <fstream>

#include "core/op_profile.h"
#include "models/actor_critic.h"
#include "models/distributions.h"
#include "models/fused_lstm.h"
#include "models/latent_memory.h"
#include "models/mlp.h"
#include "models/normalizer.h"
#include "test_helpers.h"

using namespace mvrl;

TEST_CASE("models: categorical log-probability and entropy match closed forms", "[models]") {
  const auto probs = torch::tensor({{0.2, 0.3, 0.5}}, torch::kFloat64);
  Categorical c(probs.log() + 7.0);  // unnormalised logits are normalised
  REQUIRE(c.log_prob(torch::tensor({1}, torch::kInt64)).item<double>() == Approx(std::log(0.3)));
  REQUIRE(c.entropy().item<double>() == Approx(1.0296530140645737));
  REQUIRE(c.mode().item<int64_t>() == 2);
  torch::manual_seed(0);
  const auto samples = Categorical(probs.log().expand({20000, 3})).sample();
  REQUIRE((samples == 2).to(torch::kFloat64).mean().item<double>() == Approx(0.5).margin(0.02));
}

TEST_CASE("models: Gaussian log-probability, entropy and KL match closed forms", "[models]") {
  const auto mean = torch::tensor({{0.0, 1.0}}, torch::kFloat64);
  const auto log_std = torch::tensor({0.0, std::log(2.0)}, torch::kFloat64);
  DiagGaussian g(mean, log_std);
  REQUIRE(g.log_prob(torch::tensor({{0.5, -1.0}}, torch::kFloat64)).item<double>() == Approx(-3.1560242469692907));
  REQUIRE(g.entropy().item<double>() == Approx(3.5310242469692907));
  // KL(N(0,1) || N(1, 2^2)) = log 2 + (1 + 1) / 8 - 1/2 per dimension.
  DiagGaussian a(torch::zeros({1, 1}, torch::kFloat64), torch::zeros({1}, torch::kFloat64));
  DiagGaussian b(torch::ones({1, 1}, torch::kFloat64), torch::full({1}, std::log(2.0), torch::kFloat64));
  REQUIRE(a.kl(b).item<double>() == Approx(std::log(2.0) + 2.0 / 8.0 - 0.5));
  REQUIRE(a.kl(a).item<double>() == Approx(0.0).margin(1e-12));
}

TEST_CASE("models: MLP shapes and orthogonal init", "[models]") {
  Mlp m(MlpOptions(5, {32, 16}, 3).activation(Activation::kRelu).output_gain(0.01));
  REQUIRE(m->forward(torch::randn({7, 5})).sizes() == torch::IntArrayRef({7, 3}));
  REQUIRE(m->out_features() == 3);
  const auto w = m->layers->ptr<torch::nn::LinearImpl>(0)->weight;  // [32, 5]: orthonormal columns * sqrt(2)
  REQUIRE(torch::allclose(w.t().mm(w), 2.0 * torch::eye(5), 1e-4, 1e-4));
  Mlp trunk(MlpOptions(5, {8}, 0));
  REQUIRE(trunk->forward(torch::randn({2, 5})).sizes() == torch::IntArrayRef({2, 8}));
  auto copy = std::dynamic_pointer_cast<MlpImpl>(m->clone());
  REQUIRE(torch::equal(copy->layers->ptr<torch::nn::LinearImpl>(0)->weight, w));
}

TEST_CASE("models: actor-critic shapes, feed-forward and recurrent", "[models]") {
  for (bool recurrent : {false, true})
    for (bool shared : {false, true}) {
      ActorCritic ac(ActorCriticOptions(6, 2, /*discrete=*/false).recurrent(recurrent).shared_trunk(shared));
      RecurrentState st = ac->initial_state(4);
      REQUIRE(st.defined() == recurrent);
      auto [dist, value] = ac->forward(torch::randn({4, 6}), recurrent ? &st : nullptr);
      REQUIRE(dist.sample().sizes() == torch::IntArrayRef({4, 2}));
      REQUIRE(value.sizes() == torch::IntArrayRef({4}));
      auto [sd, sv] = ac->forward_sequence(torch::randn({5, 3, 6}), torch::zeros({5, 3}, torch::kBool),
                                           ac->initial_state(3));
      REQUIRE(sv.sizes() == torch::IntArrayRef({15}));
      REQUIRE(sd.log_prob(torch::zeros({15, 2})).sizes() == torch::IntArrayRef({15}));
    }
  ActorCritic disc(ActorCriticOptions(4, 3, /*discrete=*/true));
  auto [d, v] = disc->forward(torch::randn({2, 4}));
  REQUIRE(d.sample().dtype() == torch::kInt64);
  // Small output gain: the initial policy is close to uniform.
  REQUIRE(d.entropy().mean().item<double>() == Approx(std::log(3.0)).margin(0.01));
}

TEST_CASE("models: a recurrent sequence equals stepping with resets", "[models]") {
  torch::manual_seed(1);
  ActorCritic ac(ActorCriticOptions(3, 2, true).recurrent(true));
  const auto obs = torch::randn({4, 2, 3});
  auto starts = torch::zeros({4, 2}, torch::kBool);
  starts[2][1] = true;  // env 1 starts a new episode at t = 2
  auto [seq_dist, seq_v] = ac->forward_sequence(obs, starts, ac->initial_state(2));
  RecurrentState st = ac->initial_state(2);
  for (int t = 0; t < 4; ++t) {
    st = st.reset_where(starts[t]);
    auto [d, v] = ac->forward(obs[t], &st);
    REQUIRE(torch::allclose(v, seq_v.slice(0, t * 2, t * 2 + 2), 1e-5, 1e-6));
  }
}

TEST_CASE("models: the fused LSTM equals torch's LSTM, forward and gradients, to float rounding", "[models]") {
  torch::manual_seed(3);
  const int64_t b = 5, in = 7, hidden = 6;
  torch::nn::LSTM lstm(torch::nn::LSTMOptions(in, hidden).batch_first(true));
  const std::vector<torch::Tensor> w = lstm->all_weights();
  for (int64_t t_len : {1, 4}) {
    const torch::Tensor x = torch::randn({b, t_len, in}, torch::requires_grad());
    const torch::Tensor h0 = torch::randn({b, hidden}, torch::requires_grad());
    const torch::Tensor c0 = torch::randn({b, hidden}, torch::requires_grad());
    // Weighted sums of all three outputs, so every gradient path is exercised.
    const torch::Tensor wy = torch::randn({b, t_len, hidden}), wh = torch::randn({b, hidden}), wc = torch::randn({b, hidden});
    const std::vector<torch::Tensor> inputs{x, h0, c0, w[0], w[1], w[2], w[3]};
    auto [y_ref, hc] = lstm->forward(x, std::make_tuple(h0.unsqueeze(0), c0.unsqueeze(0)));
    const torch::Tensor h_ref = std::get<0>(hc).squeeze(0), c_ref = std::get<1>(hc).squeeze(0);
    const auto g_ref = torch::autograd::grad({(y_ref * wy).sum() + (h_ref * wh).sum() + (c_ref * wc).sum()}, inputs);
    auto [y, h, c] = fused_lstm(x, h0, c0, w[0], w[1], w[2], w[3]);
    const auto g = torch::autograd::grad({(y * wy).sum() + (h * wh).sum() + (c * wc).sum()}, inputs);
    INFO("T = " << t_len);
    CHECK(torch::allclose(y, y_ref, 1e-5, 1e-6));
    CHECK(torch::allclose(h, h_ref, 1e-5, 1e-6));
    CHECK(torch::allclose(c, c_ref, 1e-5, 1e-6));
    for (size_t i = 0; i < inputs.size(); ++i) {
      INFO("gradient of input " << i);
      CHECK(torch::allclose(g[i], g_ref[i], 1e-4, 1e-5));
    }
    // Only the outputs used (the states' gradients undefined), as the multi-view model's L_p uses it.
    auto [y2, h2, c2] = fused_lstm(x, h0, c0, w[0], w[1], w[2], w[3]);
    (void)h2;
    (void)c2;
    auto [y2_ref, hc2] = lstm->forward(x, std::make_tuple(h0.unsqueeze(0), c0.unsqueeze(0)));
    (void)hc2;
    CHECK(torch::allclose(torch::autograd::grad({(y2 * wy).sum()}, {w[1]})[0],
                          torch::autograd::grad({(y2_ref * wy).sum()}, {w[1]})[0], 1e-4, 1e-5));
  }
  REQUIRE_THROWS_WITH(fused_lstm(torch::randn({b, 2, in}, torch::kFloat64), torch::zeros({b, hidden}),
                                 torch::zeros({b, hidden}), w[0], w[1], w[2], w[3]),
                      Catch::Contains("CPU float32 only"));
}

TEST_CASE("models: the latent memory trains through the fused LSTM and infers through torch's", "[models]") {
  torch::manual_seed(4);
  LatentMemory fused(LatentMemoryOptions(3, 2, true).hidden(8));
  LatentMemory plain(LatentMemoryOptions(3, 2, true).hidden(8).fused_training(false));
  torch::NoGradGuard no_grad_copy;
  for (size_t i = 0; i < fused->parameters().size(); ++i) plain->parameters()[i].copy_(fused->parameters()[i]);
  const torch::Tensor z = torch::randn({4, 5, 3});
  const torch::Tensor a = torch::randint(0, 2, {4, 5}, torch::kInt64);
  // No gradients recorded: both run torch's LSTM, so they agree to the bit.
  MemoryState s1, s2;
  CHECK(torch::equal(fused->forward_sequence(z, a, s1).mean, plain->forward_sequence(z, a, s2).mean));
  torch::AutoGradMode grad(true);
  MemoryState t1, t2;
  const DiagGaussian p1 = fused->forward_sequence(z, a, t1), p2 = plain->forward_sequence(z, a, t2);
  CHECK(torch::allclose(p1.mean, p2.mean, 1e-5, 1e-6));
  CHECK(torch::allclose(t1.c, t2.c, 1e-5, 1e-6));
  (p1.mean.sum() + p1.log_std.sum()).backward();
  (p2.mean.sum() + p2.log_std.sum()).backward();
  for (const auto& item : fused->named_parameters()) {
    INFO(item.key());
    REQUIRE(item.value().grad().defined());
    CHECK(torch::allclose(item.value().grad(), plain->named_parameters()[item.key()].grad(), 1e-4, 1e-5));
  }
}

TEST_CASE("models: the observation normaliser tracks mean and variance", "[models]") {
  ObsNormalizer n(ObsNormalizerOptions(2));
  torch::manual_seed(0);
  for (int i = 0; i < 50; ++i) n->update(torch::randn({100, 2}) * torch::tensor({2.0, 0.5}) + torch::tensor({3.0, -1.0}));
  REQUIRE(n->mean[0].item<double>() == Approx(3.0).margin(0.05));
  REQUIRE(n->mean[1].item<double>() == Approx(-1.0).margin(0.02));
  REQUIRE(std::sqrt(n->var[0].item<double>()) == Approx(2.0).margin(0.05));
  const auto z = n->normalize(torch::tensor({{3.0f, -1.0f}, {1000.0f, -1.0f}}));
  REQUIRE(z[0][0].item<float>() == Approx(0.0).margin(0.05));
  REQUIRE(z[1][0].item<float>() == Approx(10.0));  // clipped
}

TEST_CASE("op profile: each op and input shape is counted apart, windows add up, and products carry their FLOPs",
          "[models][profile]") {
  const auto a = torch::randn({64, 32}), b = torch::randn({32, 16}), c = torch::randn({8, 8});
  OpProfiler p;
  p.start();
  for (int i = 0; i < 3; ++i) (void)torch::mm(a, b);
  p.stop();
  (void)torch::mm(a, b);  // outside any window: not counted
  p.start();
  (void)torch::mm(c, c);
  REQUIRE_THROWS_AS(p.start(), std::logic_error);
  p.stop();
  const auto rows = p.table();
  auto find = [&](const std::string& shapes) {
    for (const auto& r : rows)
      if (r.name == "aten::mm" && r.shapes == shapes) return r;
    FAIL("no aten::mm with inputs " << shapes);
    return OpStat{};
  };
  const OpStat big = find("[64,32] [32,16]"), small = find("[8,8] [8,8]");
  CHECK(big.calls == 3);
  CHECK(small.calls == 1);
  CHECK(big.gflop == Approx(3 * 2.0 * 64 * 32 * 16 / 1e9));
  CHECK(small.gflop == Approx(2.0 * 8 * 8 * 8 / 1e9));
  double self = 0;
  for (const auto& r : rows) {
    CHECK(r.self_ms >= 0);
    CHECK(r.self_ms <= r.total_ms + 1e-9);
    self += r.self_ms;
  }
  CHECK(p.self_ms() == Approx(self));
  for (size_t i = 1; i < rows.size(); ++i) CHECK(rows[i - 1].self_ms >= rows[i].self_ms);
  const std::string file = mvrl_test::temp_dir("op_profile") + "/p.csv";
  p.write_csv(file);
  std::ifstream in(file);
  std::string header, first;
  std::getline(in, header);
  std::getline(in, first);
  CHECK(header == "name,shapes,calls,self_ms,total_ms,self_share,gflop,gflop_per_s");
  CHECK(first.rfind(rows[0].name + ",", 0) == 0);
}
