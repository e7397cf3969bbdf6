// PILCO's dynamics model: one GP per state dimension on (state, action),
// predicting the state difference; hyperparameters by maximising the log
// marginal likelihood with Adam through gradient_step.
#pragma once

#include "algorithms/model_based/learned_dynamics.h"
#include "models/gp/gp.h"

namespace mvrl {

struct GpFitOptions {
  int64_t iterations = 200;      // Adam steps per fit (warm-started from the last fit)
  double lr = 0.05;
  double tolerance = 1e-5;       // stop when the NLML per point improves less than this over 10 steps
};

struct GpFitResult {
  double nlml = 0.0;  // negative log marginal likelihood per point, standardised units
  int64_t iterations = 0;
};

// Fits gp's hyperparameters to its current data and updates its posterior.
GpFitResult fit_gp_hyperparameters(Gp& gp, const GpFitOptions& options);

struct GpDynamicsOptions {
  GpOptions gp{1, 1};  // in/out are set from the state and action sizes
  GpFitOptions fit;
};

// Reads "max_points", "lengthscale", "signal_std", "noise_std", "min_noise_std",
// "jitter", "fit_iterations", "fit_lr" (not finishing the section).
GpDynamicsOptions read_gp_dynamics_options(ConfigReader& c);

class GpDynamics : public LearnedDynamics {
 public:
  GpDynamics(int64_t state_dim, int64_t action_dim, GpDynamicsOptions options);
  json fit(const Transitions& data) override;
  torch::Tensor predict(const torch::Tensor& states, const torch::Tensor& actions) override;
  Gp& gp() { return gp_; }

 private:
  GpDynamicsOptions options_;
  Gp gp_;
};

}  // namespace mvrl
