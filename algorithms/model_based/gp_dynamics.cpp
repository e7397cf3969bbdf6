#include "algorithms/model_based/gp_dynamics.h"

#include <algorithm>
#include <cmath>

#include "algorithms/gradient_step.h"

namespace mvrl {

GpFitResult fit_gp_hyperparameters(Gp& gp, const GpFitOptions& o) {
  std::vector<torch::Tensor> params = gp->parameters();
  torch::optim::Adam adam(params, torch::optim::AdamOptions(o.lr));
  GpFitResult r;
  double window_start = std::numeric_limits<double>::infinity();
  for (int64_t i = 0; i < o.iterations; ++i) {
    const torch::Tensor loss = gp->negative_log_marginal_likelihood();
    r.nlml = loss.item<double>();
    r.iterations = i + 1;
    if (i % 10 == 0) {
      if (window_start - r.nlml < o.tolerance) break;
      window_start = r.nlml;
    }
    gradient_step(adam, loss, params, GradientClip{});
  }
  {
    torch::NoGradGuard no_grad;
    r.nlml = gp->negative_log_marginal_likelihood().item<double>();
  }
  gp->update_posterior();
  return r;
}

GpDynamicsOptions read_gp_dynamics_options(ConfigReader& c) {
  GpDynamicsOptions o;
  o.gp.max_points(c.integer("max_points", 300, Range::at_least(0)));
  o.gp.lengthscale(c.number("lengthscale", 1.0, Range::positive()));
  o.gp.signal_std(c.number("signal_std", 1.0, Range::positive()));
  o.gp.noise_std(c.number("noise_std", 0.1, Range::positive()));
  o.gp.min_noise_std(c.number("min_noise_std", 1e-3, Range::at_least(0)));
  o.gp.jitter(c.number("jitter", 1e-8, Range::at_least(0)));
  o.fit.iterations = c.integer("fit_iterations", 200, Range::at_least(1));
  o.fit.lr = c.number("fit_lr", 0.05, Range::positive());
  return o;
}

GpDynamics::GpDynamics(int64_t state_dim, int64_t action_dim, GpDynamicsOptions o)
    : options_([&] {
        o.gp.in(state_dim + action_dim);
        o.gp.out(state_dim);
        return o;
      }()),
      gp_(options_.gp) {}

json GpDynamics::fit(const Transitions& data) {
  gp_->set_data(torch::cat({data.states, data.actions}, 1), data.next_states - data.states);
  const GpFitResult r = fit_gp_hyperparameters(gp_, options_.fit);
  return {{"nlml", r.nlml},
          {"fit_iterations", r.iterations},
          {"points", gp_->num_points()},
          {"noise_std_mean", gp_->noise_stds().mean().item<double>()}};
}

torch::Tensor GpDynamics::predict(const torch::Tensor& states, const torch::Tensor& actions) {
  return states + gp_->predict(torch::cat({states, actions.to(states.scalar_type())}, 1)).mean;
}

}  // namespace mvrl
