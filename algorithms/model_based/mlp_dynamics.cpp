#include "algorithms/model_based/mlp_dynamics.h"

#include "algorithms/gradient_step.h"

namespace mvrl {

namespace {
// Per-column mean and std (1 for constant columns).
std::pair<torch::Tensor, torch::Tensor> moments(const torch::Tensor& t) {
  torch::Tensor s = t.std(0, /*unbiased=*/false);
  return {t.mean(0), torch::where(s > 1e-6, s, torch::ones_like(s))};
}
}  // namespace

MlpDynamicsOptions read_mlp_dynamics_options(ConfigReader& c) {
  MlpDynamicsOptions o;
  o.hidden = c.integers("hidden", o.hidden, Range::at_least(1));
  o.activation = c.choice("activation", o.activation, hidden_activation_names());
  o.lr = c.number("lr", o.lr, Range::positive());
  o.epochs = c.integer("epochs", o.epochs, Range::at_least(1));
  o.minibatch_size = c.integer("minibatch_size", o.minibatch_size, Range::at_least(1));
  return o;
}

MlpDynamics::MlpDynamics(int64_t state_dim, int64_t action_dim, MlpDynamicsOptions o)
    : options_(std::move(o)),
      net_(MlpOptions(state_dim + action_dim, options_.hidden, state_dim).activation(options_.activation)) {
  adam_ = std::make_unique<torch::optim::Adam>(net_->parameters(), torch::optim::AdamOptions(options_.lr));
}

torch::Tensor MlpDynamics::inputs(const torch::Tensor& states, const torch::Tensor& actions) const {
  return (torch::cat({states, actions.to(states.scalar_type())}, 1) - in_mean_) / in_std_;
}

json MlpDynamics::fit(const Transitions& data) {
  // The standardisation follows the data; the weights are warm-started.
  std::tie(in_mean_, in_std_) = moments(torch::cat({data.states, data.actions}, 1));
  const torch::Tensor delta = data.next_states - data.states;
  std::tie(out_mean_, out_std_) = moments(delta);
  const torch::Tensor x = inputs(data.states, data.actions), y = (delta - out_mean_) / out_std_;
  const int64_t n = x.size(0);
  const std::vector<torch::Tensor> params = net_->parameters();
  double loss_sum = 0.0;
  int64_t batches = 0;
  for (int64_t epoch = 0; epoch < options_.epochs; ++epoch) {
    const torch::Tensor order = torch::randperm(n, torch::kLong);
    const bool last = epoch + 1 == options_.epochs;
    for (int64_t b = 0; b < n; b += options_.minibatch_size) {
      const torch::Tensor idx = order.slice(0, b, std::min(n, b + options_.minibatch_size));
      const torch::Tensor loss = torch::mse_loss(net_->forward(x.index_select(0, idx)), y.index_select(0, idx));
      gradient_step(*adam_, loss, params, GradientClip{});
      if (last) {
        loss_sum += loss.item<double>();
        ++batches;
      }
    }
  }
  return {{"mse_last_epoch", loss_sum / static_cast<double>(std::max<int64_t>(batches, 1))}, {"points", n}};
}

torch::Tensor MlpDynamics::predict(const torch::Tensor& states, const torch::Tensor& actions) {
  torch::NoGradGuard no_grad;
  return states + net_->forward(inputs(states, actions)) * out_std_ + out_mean_;
}

}  // namespace mvrl
