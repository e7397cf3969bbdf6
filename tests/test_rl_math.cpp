#include "algorithms/rl_math.h"
#include "test_helpers.h"

using namespace mvrl;

TEST_CASE("rl_math: GAE with a terminated and a truncated episode matches hand values", "[rl_math]") {
  // gamma 0.9, lambda 0.8; the episode terminates at t = 1, a new one is
  // truncated at t = 3 where V(final observation) = 0.5.
  auto col = [](std::vector<double> v) { return torch::tensor(v, torch::kFloat64).unsqueeze(1); };
  const auto rewards = col({1, 1, 1, 1}), values = col({0.5, 0.4, 0.3, 0.2});
  const auto next_values = col({0.4, 7.0, 0.2, 0.5});  // 7.0: ignored, the state was terminal
  const auto terminated = col({0, 1, 0, 0}), ended = col({0, 1, 0, 1});
  const auto adv = gae_advantages(rewards, values, next_values, terminated, ended, 0.9, 0.8);
  const double expected[] = {1.292, 0.6, 1.78, 1.25};
  for (int t = 0; t < 4; ++t) REQUIRE(adv[t][0].item<double>() == Approx(expected[t]).epsilon(1e-6));
  // lambda = 1 without ends or truncation: GAE + V equals the bootstrapped discounted return.
  const auto zeros = col({0, 0, 0, 0});
  const auto nv = col({0.4, 0.3, 0.2, 2.0});
  const auto a1 = gae_advantages(rewards, values, nv, zeros, zeros, 0.9, 1.0);
  const auto ret = discounted_returns(rewards, zeros, torch::tensor({2.0}, torch::kFloat64), 0.9);
  REQUIRE(torch::allclose((a1.to(torch::kFloat64) + values).to(torch::kFloat32), ret, 1e-5));
}

TEST_CASE("rl_math: discounted returns stop at episode ends", "[rl_math]") {
  const auto r = torch::tensor({1.0, 2.0, 3.0}).unsqueeze(1);
  const auto ended = torch::tensor({0.0, 1.0, 0.0}).unsqueeze(1);
  const auto g = discounted_returns(r, ended, torch::tensor({10.0}), 0.5);
  REQUIRE(g[2][0].item<float>() == Approx(3 + 0.5 * 10));
  REQUIRE(g[1][0].item<float>() == Approx(2.0));
  REQUIRE(g[0][0].item<float>() == Approx(1 + 0.5 * 2));
}

TEST_CASE("rl_math: the clipped objective on a hand-made batch", "[rl_math]") {
  const auto ratios = torch::tensor({1.5, 0.5, 1.1, 0.7});
  const auto adv = torch::tensor({1.0, 1.0, -1.0, -1.0});
  // Per row: max(-A r, -A clip(r, 0.8, 1.2)) = -1.2, -0.5, 1.1, 0.8.
  REQUIRE(ppo_policy_loss(ratios.log(), adv, 0.2).item<float>() == Approx(0.05));
  // At ratio 1 the objective is -mean(A) and its gradient is -A / n.
  auto lr = torch::zeros({4}, torch::requires_grad());
  ppo_policy_loss(lr, adv, 0.2).backward();
  REQUIRE(torch::allclose(lr.grad(), -adv / 4));
  // Clipped rows carry no gradient.
  auto lr2 = ratios.log().clone().requires_grad_(true);
  ppo_policy_loss(lr2, adv, 0.2).backward();
  REQUIRE(lr2.grad()[0].item<float>() == 0.0f);
  REQUIRE(lr2.grad()[1].item<float>() != 0.0f);
}

TEST_CASE("rl_math: value loss, Polyak averaging, explained variance", "[rl_math]") {
  const auto v = torch::tensor({1.0, 3.0}), v_old = torch::tensor({0.0, 0.0}), R = torch::tensor({0.0, 0.0});
  REQUIRE(ppo_value_loss(v, v_old, R, 0.0).item<float>() == Approx(0.5 * (1 + 9) / 2));
  // Clipped, returns 2: v_old + clip(v - v_old) = 0.5 for both rows, error 2.25 > 1.
  REQUIRE(ppo_value_loss(v, v_old, torch::tensor({2.0, 2.0}), 0.5).item<float>() == Approx(0.5 * 2.25));
  torch::nn::Linear a(2, 1), b(2, 1);
  {
    torch::NoGradGuard g;
    a->weight.fill_(1.0);
    a->bias.fill_(1.0);
    b->weight.fill_(3.0);
    b->bias.fill_(-1.0);
  }
  polyak_update(*a, *b, 0.95);
  REQUIRE(a->weight[0][0].item<float>() == Approx(0.95 * 1 + 0.05 * 3));
  REQUIRE(a->bias[0].item<float>() == Approx(0.95 * 1 - 0.05));
  const auto y = torch::tensor({1.0, 2.0, 3.0});
  REQUIRE(explained_variance(y, y) == Approx(1.0));
  REQUIRE(explained_variance(torch::zeros({3}) + 2.0, y) == Approx(0.0));
}
