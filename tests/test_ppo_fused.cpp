// The hand-written PPO gradient against autograd on the same loss.
#include <functional>

#include "algorithms/flat_adam.h"
#include "algorithms/ppo/ppo_agent.h"
#include "algorithms/ppo/ppo_fused.h"
#include "algorithms/rl_math.h"
#include "algorithms/trainer_support.h"
#include "core/torch_generator.h"
#include "ppo_test_access.h"
#include "test_helpers.h"

using namespace mvrl;


namespace {

// The production loss (ppo_agent.h), differentiated by autograd.
torch::Tensor autograd_loss(ActorCritic& model, const PpoConfig& c, const torch::Tensor& obs,
                            const torch::Tensor& actions, const torch::Tensor& old_logp, const torch::Tensor& old_v,
                            const torch::Tensor& adv, const torch::Tensor& ret) {
  auto [dist, values] = model->forward(obs);
  std::map<std::string, double> acc;
  return ppo_minibatch_loss(dist, values, {actions, old_logp, old_v, adv, ret}, c, acc);
}

// Layers of up to 8 inputs or outputs take plain loops, wider ones BLAS:
// {16, 8} on 5 inputs has only thin layers but one, {24, 20} on 12 has both kinds.
void check_against_autograd(bool discrete, const std::string& activation, bool clip_value_loss,
                            std::vector<int64_t> hidden = {16, 8}, int64_t D = 5) {
  CAPTURE(discrete, activation, clip_value_loss, hidden, D);
  torch::manual_seed(3);
  const int64_t B = 37, A = discrete ? 3 : 2;
  PpoConfig c;
  c.entropy_coef = 0.05;
  c.clip_value_loss = clip_value_loss;
  ActorCritic model(ActorCriticOptions(D, A, discrete).hidden(hidden).activation(parse_choice("activation", activation, activation_names())).init_log_std(-0.3));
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
    // Normwise: the loops and BLAS sum the rows in different orders, and an
    // element near zero can differ by float rounding of the tensor's scale.
    const double err = (params[i].value().grad() - expected[i]).norm().item<double>();
    const double scale = expected[i].norm().item<double>();
    CAPTURE(params[i].key(), err, scale);
    REQUIRE(err <= 1e-4 * scale + 1e-6);
  }
}

}  // namespace

TEST_CASE("ppo fused: loss and gradients equal autograd's (categorical, Gaussian, tanh, relu)", "[ppo]") {
  check_against_autograd(true, "tanh", true);
  check_against_autograd(true, "relu", false);
  check_against_autograd(false, "tanh", true);
  check_against_autograd(false, "relu", false);
  check_against_autograd(true, "tanh", true, {24, 20}, 12);
  check_against_autograd(false, "relu", true, {24, 20}, 12);
}

TEST_CASE("ppo fused: only plain MLP actor-critics on the CPU take the fast path", "[ppo]") {
  PpoConfig c;
  // Configurations the fused path does not implement are refused whatever the model.
  const ActorCritic plain(ActorCriticOptions(4, 2, true));
  for (auto change : std::vector<std::function<void(PpoConfig&)>>{
           [](PpoConfig& p) { p.recurrent = true; }, [](PpoConfig& p) { p.shared_trunk = true; },
           [](PpoConfig& p) { p.state_dependent_std = true; }, [](PpoConfig& p) { p.activation = Activation::kElu; },
           [](PpoConfig& p) { p.hidden = {}; }}) {
    PpoConfig bad;
    change(bad);
    REQUIRE_FALSE(fused_ppo_unsupported(bad).empty());
    REQUIRE_FALSE(FusedPpo::supports(*plain, bad));
  }
  REQUIRE(fused_ppo_unsupported(c, "cuda") == "devices other than the CPU");
  REQUIRE(FusedPpo::supports(*ActorCritic(ActorCriticOptions(4, 2, true)), c));
  REQUIRE_FALSE(FusedPpo::supports(*ActorCritic(ActorCriticOptions(4, 2, true).recurrent(true)), c));
  REQUIRE_FALSE(FusedPpo::supports(*ActorCritic(ActorCriticOptions(4, 2, true).shared_trunk(true)), c));
  REQUIRE_FALSE(FusedPpo::supports(*ActorCritic(ActorCriticOptions(4, 2, false).state_dependent_std(true)), c));
  REQUIRE_FALSE(FusedPpo::supports(*ActorCritic(ActorCriticOptions(4, 2, true).activation(Activation::kElu)), c));
}

TEST_CASE("ppo fused: rollout inference matches the module's forward, and samples from it", "[ppo]") {
  // Widths below, at and above the kernels' 16-output blocks, row counts
  // below and above their 4-row blocks, both activations.
  struct Shape {
    std::vector<int64_t> hidden;
    int64_t rows;
    Activation activation;
  };
  const std::vector<Shape> shapes = {{{20, 12}, 6, Activation::kTanh}, {{64, 33}, 9, Activation::kRelu},
                                     {{16, 64}, 3, Activation::kTanh}};
  for (const Shape& shape : shapes)
  for (const bool discrete : {true, false}) {
    CAPTURE(discrete, shape.hidden, shape.rows);
    torch::manual_seed(5);
    const int64_t N = shape.rows, D = 4, A = discrete ? 3 : 2;
    ActorCritic model(
        ActorCriticOptions(D, A, discrete).hidden(shape.hidden).activation(shape.activation).init_log_std(-0.5));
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

namespace {

std::unique_ptr<PpoAgent> cartpole_agent(const EnvConfig& env, PpoConfig c, bool fused) {
  c.fused_update = fused;
  torch::manual_seed(21);  // the same initial parameters for both
  auto vec = make_training_vec_env(env, ViewSchedule::fixed(0), c.num_envs);
  auto adapter = ObservationAdapter::single(vec->view_spaces(), 0);
  return std::make_unique<PpoAgent>(c, adapter, std::move(vec), 100000, "train/", 5);
}

}  // namespace

TEST_CASE("ppo fused: one update from the same state gives the same parameters on both paths", "[ppo]") {
  json j = {{"name", "cartpole"}, {"views", {{{"name", "original"}, {"type", "identity"}}}}};
  ConfigReader r(j, "env");
  const EnvConfig env = read_env_config(r);
  for (const bool clip_value_loss : {false, true}) {
    CAPTURE(clip_value_loss);
    PpoConfig c;
    c.num_envs = 2;
    c.horizon = 64;
    c.epochs = 2;
    c.minibatch_size = 32;
    c.entropy_coef = 0.01;
    c.clip_value_loss = clip_value_loss;
    auto fused = cartpole_agent(env, c, true), autograd = cartpole_agent(env, c, false);
    REQUIRE(std::string(fused->update_path()) == "fused");
    REQUIRE(std::string(autograd->update_path()) == "autograd");
    const std::string dir = mvrl_test::temp_dir("ppo_paths");
    ScalarWriter log(dir + "/scalars.csv");
    const auto rollout = PpoAgentTestAccess::collect(*fused, log);
    std::vector<torch::Tensor> start;
    for (const auto& p : PpoAgentTestAccess::model(*fused)->parameters()) start.push_back(p.detach().clone());
    const auto initial = PpoAgentTestAccess::model(*autograd)->parameters();
    for (size_t i = 0; i < start.size(); ++i) REQUIRE(torch::equal(start[i], initial[i]));
    // The same minibatches on both paths (each agent shuffles with its own generator).
    for (PpoAgent* agent : {fused.get(), autograd.get()})
      PpoAgentTestAccess::set_shuffle(*agent, [g = make_cpu_generator(8)](int64_t n) mutable {
        return torch::randperm(n, g, torch::TensorOptions().dtype(torch::kInt64));
      });
    const PpoStats a = PpoAgentTestAccess::update(*fused, rollout);
    const PpoStats b = PpoAgentTestAccess::update(*autograd, rollout);
    const auto pa = PpoAgentTestAccess::model(*fused)->parameters(), pb = PpoAgentTestAccess::model(*autograd)->parameters();
    double moved = 0, differ = 0;
    for (size_t i = 0; i < pa.size(); ++i) {
      moved = std::max(moved, (pa[i] - start[i]).abs().max().item<double>());
      differ = std::max(differ, (pa[i] - pb[i]).abs().max().item<double>());
    }
    INFO("largest parameter change " << moved << ", largest difference between the paths " << differ);
    REQUIRE(moved > 1e-3);
    REQUIRE(differ < 1e-5);
    for (const char* k : {"policy_loss", "value_loss", "entropy", "approx_kl"})
      REQUIRE(a.values.at(k) == Approx(b.values.at(k)).epsilon(1e-4).margin(1e-6));
  }
}
