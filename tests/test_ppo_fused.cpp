// The hand-written PPO gradient against autograd on the same loss.
#include "algorithms/flat_adam.h"
#include "algorithms/ppo/ppo_fused.h"
#include "algorithms/rl_math.h"
#include "test_helpers.h"

using namespace mvrl;

namespace {

// PpoAgent::minibatch_loss's maths with autograd.
torch::Tensor autograd_loss(ActorCritic& model, const PpoConfig& c, const torch::Tensor& obs,
                            const torch::Tensor& actions, const torch::Tensor& old_logp, const torch::Tensor& old_v,
                            torch::Tensor adv, const torch::Tensor& ret) {
  auto [dist, values] = model->forward(obs);
  if (c.normalize_advantages) adv = (adv - adv.mean()) / (adv.std() + 1e-8);
  const torch::Tensor log_ratio = dist.log_prob(actions) - old_logp;
  return ppo_policy_loss(log_ratio, adv, c.clip) - c.entropy_coef * dist.entropy().mean() +
         c.value_coef * ppo_value_loss(values, old_v, ret, c.clip_value_loss ? c.clip : 0.0);
}

void check_against_autograd(bool discrete, const std::string& activation, bool clip_value_loss) {
  CAPTURE(discrete, activation, clip_value_loss);
  torch::manual_seed(3);
  const int64_t B = 37, D = 5, A = discrete ? 3 : 2;
  PpoConfig c;
  c.entropy_coef = 0.05;
  c.clip_value_loss = clip_value_loss;
  ActorCritic model(ActorCriticOptions(D, A, discrete).hidden({16, 8}).activation(activation).init_log_std(-0.3));
  // Larger output weights than PPO's init, so ratios leave the clip range.
  {
    torch::NoGradGuard g;
    for (auto& p : model->parameters()) p.add_(torch::randn_like(p) * 0.3);
  }
  FlatAdam adam(model->parameters(), FlatAdamOptions{});
  const torch::Tensor obs = torch::randn({B, D});
  const torch::Tensor actions = discrete ? torch::randint(A, {B}, torch::kInt64) : torch::randn({B, A});
  torch::Tensor old_logp;
  {
    torch::NoGradGuard g;
    old_logp = model->forward(obs).first.log_prob(actions) + 0.4 * torch::randn({B});  // some rows clipped
  }
  const torch::Tensor old_v = torch::randn({B}), adv = torch::randn({B}) * 2 + 0.5, ret = torch::randn({B});

  adam.zero_grad();
  const torch::Tensor loss = autograd_loss(model, c, obs, actions, old_logp, old_v, adv, ret);
  loss.backward();
  std::vector<torch::Tensor> expected;
  for (const auto& p : model->parameters()) expected.push_back(p.grad().clone());

  FusedPpo fused(*model, c);
  std::map<std::string, double> acc;
  adam.zero_grad();
  const double fused_loss = fused.loss_and_grad(obs, actions, old_logp, old_v, adv, ret, acc);
  REQUIRE(fused_loss == Approx(loss.item<double>()).epsilon(1e-5));
  REQUIRE(acc["clip_fraction"] > 0.05);  // the clipped branch was exercised
  REQUIRE(acc["clip_fraction"] < 0.95);
  const auto params = model->named_parameters();
  for (size_t i = 0; i < params.size(); ++i) {
    CAPTURE(params[i].key());
    REQUIRE(torch::allclose(params[i].value().grad(), expected[i], 1e-4, 1e-5));
  }
}

}  // namespace

TEST_CASE("ppo fused: loss and gradients equal autograd's (categorical, Gaussian, tanh, relu)", "[ppo]") {
  check_against_autograd(true, "tanh", true);
  check_against_autograd(true, "relu", false);
  check_against_autograd(false, "tanh", true);
  check_against_autograd(false, "relu", false);
}

TEST_CASE("ppo fused: only plain MLP actor-critics on the CPU take the fast path", "[ppo]") {
  PpoConfig c;
  REQUIRE(FusedPpo::supports(*ActorCritic(ActorCriticOptions(4, 2, true)), c));
  REQUIRE_FALSE(FusedPpo::supports(*ActorCritic(ActorCriticOptions(4, 2, true).recurrent(true)), c));
  REQUIRE_FALSE(FusedPpo::supports(*ActorCritic(ActorCriticOptions(4, 2, true).shared_trunk(true)), c));
  REQUIRE_FALSE(FusedPpo::supports(*ActorCritic(ActorCriticOptions(4, 2, false).state_dependent_std(true)), c));
  REQUIRE_FALSE(FusedPpo::supports(*ActorCritic(ActorCriticOptions(4, 2, true).activation("elu")), c));
}

TEST_CASE("ppo fused: rollout inference matches the module's forward, and samples from it", "[ppo]") {
  for (const bool discrete : {true, false}) {
    CAPTURE(discrete);
    torch::manual_seed(5);
    const int64_t N = 6, D = 4, A = discrete ? 3 : 2;
    ActorCritic model(ActorCriticOptions(D, A, discrete).hidden({20, 12}).init_log_std(-0.5));
    {
      torch::NoGradGuard g;
      for (auto& p : model->parameters()) p.add_(torch::randn_like(p) * 0.3);
    }
    FlatAdam adam(model->parameters(), FlatAdamOptions{});
    FusedPpo fused(*model, PpoConfig{});
    fused.prepare_act();
    const torch::Tensor obs = torch::randn({N, D});
    torch::NoGradGuard g;
    auto [dist, values] = model->forward(obs);
    const auto mode = fused.act(obs, /*deterministic=*/true);
    REQUIRE(torch::allclose(mode.value, values, 1e-4, 1e-5));
    if (discrete)
      REQUIRE(torch::equal(mode.action, dist.mode()));
    else
      REQUIRE(torch::allclose(mode.action, dist.mode(), 1e-4, 1e-5));
    const auto sampled = fused.act(obs);
    REQUIRE(torch::allclose(sampled.log_prob, dist.log_prob(sampled.action), 1e-4, 1e-5));
    // Sampling follows the distribution: action frequencies over many draws.
    if (discrete) {
      const torch::Tensor one = obs.slice(0, 0, 1).expand({4000, D}).contiguous();
      const auto many = fused.act(one);
      const torch::Tensor freq = torch::bincount(many.action, {}, A).to(torch::kFloat32) / 4000.0;
      REQUIRE(torch::allclose(freq, dist.categorical->logits[0].exp(), 0.0, 0.03));
    }
  }
}
